// deeptam convert: float weights (.npz of train, or an original TensorFlow checkpoint)
// -> float32 .dtq models of the DeepTAM networks (quantize them with `deeptam quantize`).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "cli/cli_util.h"
#include "cli/commands.h"
#include "quant/deeptam_graphs.h"
#include "quant/weight_sources.h"

namespace deeptam {
namespace cli {
namespace {

struct ConvertOptions {
  std::string from = "npz";
  std::string input;
  std::string arch;
  std::string out;
  double width = 1.0;
  int labels = 32;
  std::string resolution;
  bool allow_unknown = false;
};

bool parse_resolution(const std::string& s, int* w, int* h) {
  if (s.empty()) return true;
  return std::sscanf(s.c_str(), "%dx%d", w, h) == 2 && *w > 0 && *h > 0;
}

// The network of `arch` as the options describe it; false when --resolution is not WxH.
bool net_config(const ConvertOptions& o, const std::string& arch, quant::NetConfig* cfg) {
  cfg->arch = arch;
  cfg->width = o.width;
  cfg->labels = o.labels;
  return parse_resolution(o.resolution, &cfg->width_px, &cfg->height_px);
}

// A build with zero weights: the variables the build reads (*count, for the progress bar) and
// every variable of the checkpoint layout, heads pruned at inference included (*known, so that
// predict_flow0 or the dead cv_encoder/conv0 are not reported as unknown). Fails (printed) when
// the options describe no network.
Status probe_network(const ConvertOptions& o, const std::string& arch, size_t* count,
                     std::set<std::string>* known) {
  quant::NetConfig cfg;
  if (!net_config(o, arch, &cfg)) {
    std::fprintf(stderr, "deeptam convert: --resolution '%s' is not WxH\n", o.resolution.c_str());
    return Status::kInvalidArgument;
  }
  *count = 0;
  for (bool full : {false, true}) {
    quant::NetConfig probe_cfg = cfg;
    probe_cfg.include_unused = full;
    quant::DtqWriter probe;
    std::string error;
    const quant::WeightSource counter = [&](const std::string& n, const std::vector<int64_t>& s,
                                            std::vector<float>* v, std::string* e) {
      if (!full) ++*count;
      known->insert(n);
      return quant::zero_weights()(n, s, v, e);
    };
    const Status st = quant::build_network(probe_cfg, counter, &probe, &error);
    if (st != Status::kOk) {
      std::fprintf(stderr, "deeptam convert: %s\n", error.c_str());
      return st;
    }
  }
  return Status::kOk;
}

// The networks --arch names: the three tracking levels (each at its own size) or one.
std::vector<std::pair<std::string, ConvertOptions>> networks(const ConvertOptions& o) {
  if (o.arch != "tracking") return {{o.arch, o}};
  ConvertOptions lo = o;
  lo.resolution.clear();  // each level has its own fixed size
  return {{"tracking1", lo}, {"tracking2", lo}, {"tracking3", lo}};
}

// The options that cannot run (exit 2): --from, --resolution, and a network they describe that
// does not exist.
Status check_options(const ConvertOptions& o) {
  if (o.from != "npz" && o.from != "tf-checkpoint") {
    std::fprintf(stderr, "deeptam convert: --from must be npz or tf-checkpoint, not '%s'\n",
                 o.from.c_str());
    return Status::kInvalidArgument;
  }
  for (const auto& n : networks(o)) {
    size_t count = 0;
    std::set<std::string> known;
    DEEPTAM_RETURN_IF_ERROR(probe_network(n.second, n.first, &count, &known));
  }
  return Status::kOk;
}

Status convert_one(const ConvertOptions& o, const std::string& arch,
                   const quant::WeightSource& source, const quant::UsedNames& used,
                   const std::vector<std::string>& all_names, const std::string& out_path) {
  size_t count = 0;
  std::set<std::string> known;
  quant::NetConfig cfg;
  if (!net_config(o, arch, &cfg) || probe_network(o, arch, &count, &known) != Status::kOk) {
    return Status::kInvalidArgument;  // not reached after check_options()
  }
  std::fprintf(stderr, "deeptam convert: %s (%zu variables) from %s\n", arch.c_str(), count,
               o.input.c_str());
  size_t done = 0;
  const quant::WeightSource with_progress = [&](const std::string& n, const std::vector<int64_t>& s,
                                                std::vector<float>* v, std::string* e) {
    const Status st = source(n, s, v, e);
    if (st == Status::kOk) {
      progress_bar("convert", static_cast<long long>(++done), static_cast<long long>(count), n);
    }
    return st;
  };
  quant::DtqWriter writer;
  std::string error;
  Status st = quant::build_network(cfg, with_progress, &writer, &error);
  if (st != Status::kOk) {
    std::fprintf(stderr, "\ndeeptam convert: %s\n", error.c_str());
    return st;
  }
  static_cast<void>(used);
  const std::vector<std::string> unknown = quant::unknown_variables(all_names, known, arch);
  if (!unknown.empty()) {
    std::fprintf(stderr,
                 "deeptam convert: %s: %zu variable(s) in the file are not part of the network:\n",
                 arch.c_str(), unknown.size());
    for (const std::string& n : unknown) std::fprintf(stderr, "  %s\n", n.c_str());
    if (!o.allow_unknown) {
      std::fprintf(stderr,
                   "(wrong --arch/--width/--labels? pass --allow-unknown to convert anyway)\n");
      return Status::kInvalidArgument;
    }
  }
  // A training snapshot (the published DeepTAM files) also holds the optimizer state and the
  // other networks of its checkpoint: say what was left out, so nothing is dropped silently.
  size_t training = 0, other = 0;
  for (const std::string& n : all_names) {
    if (known.count(n) != 0) continue;
    if (quant::is_training_state(n)) {
      ++training;
    } else if (!quant::in_network_scope(n, arch)) {
      ++other;
    }
  }
  if (training + other > 0) {
    std::fprintf(stderr,
                 "deeptam convert: %s: ignored %zu training-state tensor(s) (optimizer slots, beta "
                 "powers, global_step) and %zu outside its scopes (other networks)\n",
                 arch.c_str(), training, other);
  }
  writer.set_meta("source", o.from + ":" + o.input);
  st = writer.write_file(out_path, &error);
  if (st != Status::kOk) {
    std::fprintf(stderr, "deeptam convert: %s: %s\n", out_path.c_str(), error.c_str());
    return st;
  }
  std::printf("%s: %s written\n", arch.c_str(), out_path.c_str());
  return Status::kOk;
}

// Runs after check_options().
Status run_convert(const ConvertOptions& o) {
  quant::NpzFile npz;
  quant::TfCheckpoint ckpt;
  std::vector<std::string> names;
  quant::UsedNames used = std::make_shared<std::set<std::string>>();
  quant::WeightSource source;
  std::string error;
  const Status st =
      o.from == "npz" ? quant::read_npz(o.input, &npz, &error) : ckpt.open(o.input, &error);
  if (st != Status::kOk) {
    std::fprintf(stderr, "deeptam convert: %s\n", error.c_str());
    return st;
  }
  if (o.from == "npz") {
    names = npz.names;
    source = quant::npz_weight_source(&npz, used);
  } else {
    for (const quant::TfTensorInfo& t : ckpt.tensors()) names.push_back(t.name);
    source = quant::checkpoint_weight_source(&ckpt, used);
  }
  if (o.arch != "tracking") return convert_one(o, o.arch, source, used, names, o.out);
  // The tracker is three networks: one file per level in the --out folder.
  if (!make_output_dir("deeptam convert", o.out)) return Status::kDeviceError;
  for (const auto& n : networks(o)) {
    DEEPTAM_RETURN_IF_ERROR(
        convert_one(n.second, n.first, source, used, names, o.out + "/" + n.first + ".dtq"));
  }
  return Status::kOk;
}

}  // namespace

void add_convert_command(CLI::App& app) {
  auto o = std::make_shared<ConvertOptions>();
  CLI::App* cmd = app.add_subcommand(
      "convert",
      "Float weights (.npz or TensorFlow checkpoint) -> float32 .dtq of a DeepTAM network");
  cmd->add_option("input", o->input, "weights: an .npz, or a checkpoint prefix (PATH/model.ckpt)")
      ->required();
  cmd->add_option("--from", o->from, "npz | tf-checkpoint")->capture_default_str();
  cmd->add_option("--arch", o->arch,
                  "tracking (all three levels; --out is a folder) | tracking1 | tracking2 | "
                  "tracking3 | mapping_fb | mapping_nb | mapping_refine")
      ->required();
  cmd->add_option("--out", o->out, "output .dtq (a folder for --arch tracking)")->required();
  cmd->add_option("--width", o->width, "width multiplier the weights were trained with")
      ->capture_default_str();
  cmd->add_option("--labels", o->labels, "depth labels of the mapping networks")
      ->capture_default_str();
  cmd->add_option("--resolution", o->resolution, "input WxH (default: the network's)");
  cmd->add_flag(
      "--allow-unknown", o->allow_unknown,
      "convert even if the file holds variables of this network's scopes that it does not use");
  cmd->callback([o]() {
    if (check_options(*o) != Status::kOk) throw CLI::RuntimeError(2);
    if (run_convert(*o) != Status::kOk) throw CLI::RuntimeError(1);
  });
}

}  // namespace cli
}  // namespace deeptam
