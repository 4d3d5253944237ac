// Small helpers every `deeptam` command shares: output folders and the progress bar.
#ifndef DEEPTAM_CLI_CLI_UTIL_H_
#define DEEPTAM_CLI_CLI_UTIL_H_

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

namespace deeptam {
namespace cli {

/// `mkdir -p`: true when `path` exists as a folder afterwards.
inline bool make_dirs(const std::string& path) {
  for (size_t i = 1; i <= path.size(); ++i) {
    if (i != path.size() && path[i] != '/') continue;
    const std::string prefix = path.substr(0, i);
    if (::mkdir(prefix.c_str(), 0755) == 0 || errno == EEXIST) {
      struct stat st;
      if (::stat(prefix.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) continue;
    }
    return false;
  }
  return true;
}

/// Creates an output folder before any work is done, so that a run cannot compute for minutes
/// and then fail to write; prints "TOOL: cannot create output folder PATH: reason".
inline bool make_output_dir(const char* tool, const std::string& path) {
  if (make_dirs(path)) return true;
  std::fprintf(stderr, "%s: cannot create output folder %s: %s\n", tool, path.c_str(),
               std::strerror(errno));
  return false;
}

/// One progress bar for every command: redrawn in place on a terminal; in a log (stderr not a
/// TTY) only the final count, since every redraw there would be a line of its own.
/// `detail` (e.g. the current layer, or a rate) follows the count.
inline void progress_bar(const char* stage, long long done, long long total,
                         const std::string& detail = std::string()) {
  static const bool tty = isatty(fileno(stderr)) != 0;
  if (!tty) {
    if (done >= total) std::fprintf(stderr, "%-10s %lld/%lld\n", stage, done, total);
    return;
  }
  const int width = 30;
  const int fill = total > 0 ? static_cast<int>(done * width / total) : width;
  std::fprintf(stderr, "\r%-10s [%s%s] %lld/%lld %-50.50s", stage,
               std::string(static_cast<size_t>(fill), '#').c_str(),
               std::string(static_cast<size_t>(width - fill), ' ').c_str(), done, total,
               detail.c_str());
  if (done >= total) std::fprintf(stderr, "\n");
}

}  // namespace cli
}  // namespace deeptam

#endif  // DEEPTAM_CLI_CLI_UTIL_H_
