// Model selection shared by the commands: `--model NAME|DIR --precision int8|float`.
//
// DIR: a folder holding the networks' .dtq files (tracking1.dtq ... mapping_refine.dtq).
// NAME (no '/', not an existing folder): a shipped model, models/NAME/<precision>/ under
// $DEEPTAM_MODELS_DIR or, by default, the installed models (PREFIX/share/deeptam/models next to
// PREFIX/bin/deeptam, as the .deb lays them out) or else the source tree's models/
// (models/README.md).
#ifndef DEEPTAM_CLI_MODEL_DIR_H_
#define DEEPTAM_CLI_MODEL_DIR_H_

#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

#ifndef DEEPTAM_MODELS_DIR_DEFAULT
#define DEEPTAM_MODELS_DIR_DEFAULT "models"
#endif

namespace deeptam {
namespace cli {

/// The model the commands use when none is given.
constexpr const char* kDefaultModelName = "deeptam-edge";

inline bool is_directory(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

inline bool is_file(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

/// PREFIX/share/deeptam/models when this program is PREFIX/bin/deeptam and that folder exists
/// (an installed package, wherever its prefix is); empty otherwise (a build tree).
inline std::string installed_models_root() {
  char exe[4096];
  const ssize_t n = ::readlink("/proc/self/exe", exe, sizeof(exe) - 1);
  if (n <= 0) return "";
  std::string path(exe, static_cast<size_t>(n));
  const size_t slash = path.rfind('/');
  if (slash == std::string::npos) return "";
  const std::string root = path.substr(0, slash) + "/../share/deeptam/models";
  return is_directory(root) ? root : "";
}

inline std::string models_root() {
  const char* env = std::getenv("DEEPTAM_MODELS_DIR");
  if (env != nullptr && env[0] != '\0') return env;
  const std::string installed = installed_models_root();
  return installed.empty() ? DEEPTAM_MODELS_DIR_DEFAULT : installed;
}

/// `model` (NAME or DIR) and `precision` (int8 | float) -> *dir. Returns false with *error set.
inline bool resolve_model_dir(const std::string& model, const std::string& precision,
                              std::string* dir, std::string* error) {
  if (precision != "int8" && precision != "float") {
    *error = "--precision '" + precision + "' is not int8 or float";
    return false;
  }
  if (model.find('/') != std::string::npos || is_directory(model)) {
    if (!is_directory(model)) {
      *error = "model folder '" + model + "' does not exist";
      return false;
    }
    *dir = model;
    return true;
  }
  const std::string named = models_root() + "/" + model + "/" + precision;
  if (!is_directory(named)) {
    // A shipped model may come without a precision folder that its card says how to make
    // (deeptam-full/float is generated, not committed, to keep the repository lean).
    const std::string card = models_root() + "/" + model + "/README.md";
    *error = "no model named '" + model + "' with precision " + precision + " (looked for " +
             named + (is_file(card) ? "; " + card + " says how to make it" : "") +
             "; set DEEPTAM_MODELS_DIR or give a folder)";
    return false;
  }
  *dir = named;
  return true;
}

/// Tracking levels a model folder holds: 1..3 consecutive tracking<L>.dtq from level 1, 0 if
/// tracking1.dtq is missing. A coarse model (no tracking3.dtq) runs TrackerOptions::levels < 3.
inline int tracking_levels_in(const std::string& dir) {
  int n = 0;
  while (n < 3 && is_file(dir + "/tracking" + std::to_string(n + 1) + ".dtq")) ++n;
  return n;
}

/// A model folder whose mapping is the fixed band only: mapping_fb.dtq without mapping_nb.dtq
/// (MapperOptions::fixed_band_only, no narrow-band iterations).
inline bool fixed_band_only_in(const std::string& dir) {
  return is_file(dir + "/mapping_fb.dtq") && !is_file(dir + "/mapping_nb.dtq");
}

}  // namespace cli
}  // namespace deeptam

#endif  // DEEPTAM_CLI_MODEL_DIR_H_
