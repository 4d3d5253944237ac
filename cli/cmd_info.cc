// deeptam info MODEL.dtq [--json]: ops, tensors, parameters, MACs, weight and arena bytes.
// deeptam info --arch NAME [--width W --labels L --resolution WxH] [--json]: the same figures
// for a DeepTAM network built in memory (quant/deeptam_graphs.h): params = every checkpoint
// parameter (unused heads included), macs = MACs needed at inference (unused heads pruned).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/mapped_file.h"
#include "deeptam/dispatch.h"
#include "deeptam/engine.h"
#include "deeptam/model.h"
#include "deeptam/model_stats.h"
#include "host/io/json_out.h"
#include "quant/deeptam_graphs.h"

namespace deeptam {
namespace cli {
namespace {

struct InfoOptions {
  std::string model;
  std::string arch;
  double width = 1.0;
  int labels = 32;
  std::string resolution;
  bool json = false;
  bool verbose = false;
};

std::string dims_string(const TensorInfo& t) {
  std::string s = "[";
  for (int i = 0; i < t.rank; ++i) s += (i ? "," : "") + std::to_string(t.dims[i]);
  return s + "]";
}

double fragmentation(const ArenaRequirements& req) {
  return req.live_lower_bound_bytes > 0 ? static_cast<double>(req.scratch_bytes) /
                                              static_cast<double>(req.live_lower_bound_bytes)
                                        : 1.0;
}

io::Json model_json(const std::string& file, const ModelView& model, const ModelStats& stats,
                    const ArenaRequirements& req) {
  io::Json meta = io::Json::object();
  for (int32_t i = 0; i < model.num_meta(); ++i) {
    const char* k = nullptr;
    const char* v = nullptr;
    model.meta_at(i, &k, &v);
    meta[k] = v;
  }
  io::Json ops = io::Json::array();
  for (int32_t i = 0; i < model.num_ops(); ++i) {
    const OpInfo op = model.op(i);
    ops.push_back({{"name", op.name},
                   {"type", op_type_name(op.type)},
                   {"macs", op_macs(model, i)},
                   {"params", op_params(model, i)}});
  }
  return {{"file", file},
          {"version",
           std::to_string(model.version_major()) + "." + std::to_string(model.version_minor())},
          {"params", stats.params},
          {"macs", stats.macs},
          {"weight_bytes", stats.weight_bytes},
          {"arena_bytes", req.total_bytes},
          {"arena_persistent_bytes", req.persistent_bytes},
          {"arena_scratch_bytes", req.scratch_bytes},
          {"arena_live_lower_bound_bytes", req.live_lower_bound_bytes},
          {"arena_fragmentation", io::json_number(fragmentation(req), "%.4f")},
          {"num_tensors", model.num_tensors()},
          {"num_ops", model.num_ops()},
          {"meta", std::move(meta)},
          {"ops", std::move(ops)}};
}

Status run_info(const InfoOptions& o) {
  MappedFile file;
  std::string error;
  const Status opened = file.open(o.model, &error);
  if (opened != Status::kOk) {
    std::fprintf(stderr, "deeptam info: %s\n", error.c_str());
    return opened;
  }
  ModelView model;
  ErrorInfo err;
  if (ModelView::parse(file.data(), file.size(), &model, &err) != Status::kOk) {
    std::fprintf(stderr, "deeptam info: %s: %s: %s\n", o.model.c_str(), status_string(err.status()),
                 err.message());
    return err.status();
  }
  const ModelStats stats = model_stats(model);
  const KernelTable& kernels = default_kernels();
  EngineOptions options;
  ArenaRequirements req;
  ErrorInfo plan_err;
  const Status ps =
      required_arena_bytes(model, kernels, kernels.runnable, options, &req, &plan_err);
  if (ps != Status::kOk) {
    std::fprintf(stderr, "deeptam info: %s: cannot plan: %s\n", o.model.c_str(),
                 plan_err.message());
    return ps;
  }
  const double frag = fragmentation(req);
  if (o.json) {
    std::fputs(io::json_document(model_json(o.model, model, stats, req)).c_str(), stdout);
    return Status::kOk;
  }
  std::printf("model        %s (format %u.%u)\n", o.model.c_str(), model.version_major(),
              model.version_minor());
  for (int32_t i = 0; i < model.num_meta(); ++i) {
    const char* k = nullptr;
    const char* v = nullptr;
    model.meta_at(i, &k, &v);
    std::printf("meta         %s = %s\n", k, v);
  }
  std::printf("ops          %d\ntensors      %d\n", model.num_ops(), model.num_tensors());
  std::printf("params       %lld\nmacs         %lld\nweight bytes %lld\n",
              static_cast<long long>(stats.params), static_cast<long long>(stats.macs),
              static_cast<long long>(stats.weight_bytes));
  std::printf("arena bytes  %zu (persistent %zu + scratch %zu; live lower bound %zu, ratio %.3f)\n",
              req.total_bytes, req.persistent_bytes, req.scratch_bytes, req.live_lower_bound_bytes,
              frag);
  std::printf("\n%-4s %-40s %-15s %14s %10s\n", "#", "op", "type", "MACs", "params");
  for (int32_t i = 0; i < model.num_ops(); ++i) {
    const OpInfo op = model.op(i);
    std::printf("%-4d %-40s %-15s %14lld %10lld\n", i, op.name, op_type_name(op.type),
                static_cast<long long>(op_macs(model, i)),
                static_cast<long long>(op_params(model, i)));
  }
  if (o.verbose) {
    std::printf("\n%-4s %-40s %-5s %-20s %-8s %s\n", "#", "tensor", "dtype", "dims", "kind",
                "quant");
    for (int32_t t = 0; t < model.num_tensors(); ++t) {
      const TensorInfo ti = model.tensor(t);
      std::printf("%-4d %-40s %-5s %-20s %-8s ", t, ti.name, dtype_name(ti.dtype),
                  dims_string(ti).c_str(), ti.is_constant ? "const" : "act");
      if (ti.quant.count == 1) {
        std::printf("scale %.6g zp %d\n", static_cast<double>(ti.quant.scale[0]),
                    ti.quant.zero_point[0]);
      } else if (ti.quant.count > 1) {
        std::printf("per-channel (%d, axis %d)\n", ti.quant.count, ti.quant.axis);
      } else {
        std::printf("-\n");
      }
    }
  }
  return Status::kOk;
}

// --arch: one network, or the three tracking levels.
struct ArchRow {
  std::string arch;
  std::string resolution;
  quant::NetworkFigures fig;
};

bool parse_resolution(const std::string& s, int* w, int* h) {
  const size_t x = s.find_first_of("xX");
  if (x == std::string::npos) return false;
  try {
    size_t a = 0, b = 0;
    *w = std::stoi(s.substr(0, x), &a);
    *h = std::stoi(s.substr(x + 1), &b);
    return a == x && b == s.size() - x - 1 && *w > 0 && *h > 0;
  } catch (...) {
    return false;
  }
}

io::Json fig_json(const ArchRow& r) {
  const quant::NetworkFigures& f = r.fig;
  return {{"arch", r.arch},
          {"resolution", r.resolution},
          {"params", f.params},
          {"macs", f.macs},
          {"macs_all", f.macs_all},
          {"params_needed", f.params_needed},
          {"num_ops", f.num_ops},
          {"arena_bytes", f.arena.total_bytes},
          {"arena_persistent_bytes", f.arena.persistent_bytes},
          {"arena_scratch_bytes", f.arena.scratch_bytes},
          {"arena_live_lower_bound_bytes", f.arena.live_lower_bound_bytes},
          {"arena_fragmentation", io::json_number(fragmentation(f.arena), "%.4f")}};
}

Status run_arch_info(const InfoOptions& o) {
  static const char* const kArchs[] = {"tracking",   "tracking1",  "tracking2",     "tracking3",
                                       "mapping_fb", "mapping_nb", "mapping_refine"};
  bool known = false;
  for (const char* a : kArchs) known = known || o.arch == a;
  if (!known) {
    std::fprintf(stderr,
                 "deeptam info: unknown --arch '%s' (tracking, tracking1, tracking2, tracking3, "
                 "mapping_fb, mapping_nb, mapping_refine)\n",
                 o.arch.c_str());
    return Status::kInvalidArgument;
  }
  int w = 0, h = 0;
  if (!o.resolution.empty() && !parse_resolution(o.resolution, &w, &h)) {
    std::fprintf(stderr, "deeptam info: --resolution '%s' is not WxH\n", o.resolution.c_str());
    return Status::kInvalidArgument;
  }
  std::vector<ArchRow> rows;
  std::vector<quant::NetConfig> configs;
  if (o.arch == "tracking") {
    // --resolution is the level-3 (full) size; levels 2 and 1 are its halves and quarters.
    if (w != 0 && (w % 4 != 0 || h % 4 != 0)) {
      std::fprintf(stderr, "deeptam info: tracking --resolution must be divisible by 4\n");
      return Status::kInvalidArgument;
    }
    for (int level = 1; level <= 3; ++level) {
      quant::NetConfig c;
      c.arch = "tracking" + std::to_string(level);
      c.width_px = w >> (3 - level);
      c.height_px = h >> (3 - level);
      configs.push_back(c);
    }
  } else {
    quant::NetConfig c;
    c.arch = o.arch;
    c.width_px = w;
    c.height_px = h;
    configs.push_back(c);
  }
  for (quant::NetConfig& c : configs) {
    c.width = o.width;
    c.labels = o.labels;
    ArchRow row;
    row.arch = c.arch;
    std::string error;
    const Status measured = quant::measure_network(c, &row.fig, &error);
    if (measured != Status::kOk) {
      std::fprintf(stderr, "deeptam info: %s\n", error.c_str());
      return measured;
    }
    const int dw = c.arch.rfind("tracking", 0) == 0 ? 80 << (c.arch.back() - '1') : 320;
    const int dh = c.arch.rfind("tracking", 0) == 0 ? 60 << (c.arch.back() - '1') : 240;
    row.resolution = std::to_string(c.width_px ? c.width_px : dw) + "x" +
                     std::to_string(c.height_px ? c.height_px : dh);
    rows.push_back(row);
  }
  const bool mapping = o.arch.rfind("mapping", 0) == 0;
  if (rows.size() == 1) {
    if (o.json) {
      io::Json j = fig_json(rows[0]);
      j["width"] = io::json_number(o.width, "%g");
      j["labels"] = mapping ? o.labels : 0;
      std::fputs(io::json_document(j).c_str(), stdout);
    } else {
      const quant::NetworkFigures& f = rows[0].fig;
      std::printf("arch         %s (width %g%s, %s)\n", o.arch.c_str(), o.width,
                  mapping ? (", labels " + std::to_string(o.labels)).c_str() : "",
                  rows[0].resolution.c_str());
      std::printf("params       %lld (every checkpoint parameter; %lld in the inference graph)\n",
                  static_cast<long long>(f.params), static_cast<long long>(f.params_needed));
      std::printf("macs         %lld needed at inference (%lld with unused heads)\n",
                  static_cast<long long>(f.macs), static_cast<long long>(f.macs_all));
      std::printf("arena bytes  %zu (persistent %zu + scratch %zu; live lower bound %zu)\n",
                  f.arena.total_bytes, f.arena.persistent_bytes, f.arena.scratch_bytes,
                  f.arena.live_lower_bound_bytes);
    }
    return Status::kOk;
  }
  quant::NetworkFigures total;
  for (const ArchRow& r : rows) {
    total.params += r.fig.params;
    total.macs += r.fig.macs;
    total.macs_all += r.fig.macs_all;
    total.params_needed += r.fig.params_needed;
    total.arena.total_bytes += r.fig.arena.total_bytes;
  }
  if (o.json) {
    // arena_bytes: the three level engines held at once (sum of their arenas).
    io::Json levels = io::Json::array();
    for (const ArchRow& r : rows) levels.push_back(fig_json(r));
    std::fputs(io::json_document({{"arch", "tracking"},
                                  {"width", io::json_number(o.width, "%g")},
                                  {"params", total.params},
                                  {"macs", total.macs},
                                  {"macs_all", total.macs_all},
                                  {"params_needed", total.params_needed},
                                  {"arena_bytes", total.arena.total_bytes},
                                  {"levels", std::move(levels)}})
                   .c_str(),
               stdout);
    return Status::kOk;
  }
  std::printf("arch         tracking (width %g), one iteration of the three levels\n", o.width);
  std::printf(
      "params       %lld (every checkpoint parameter)\nmacs         %lld needed (%lld "
      "with unused heads)\narena bytes  %zu (sum of the three level engines)\n",
      static_cast<long long>(total.params), static_cast<long long>(total.macs),
      static_cast<long long>(total.macs_all), total.arena.total_bytes);
  std::printf("\n%-10s %-8s %12s %14s %14s %12s\n", "level", "WxH", "params", "macs", "macs_all",
              "arena");
  for (const ArchRow& r : rows) {
    std::printf("%-10s %-8s %12lld %14lld %14lld %12zu\n", r.arch.c_str(), r.resolution.c_str(),
                static_cast<long long>(r.fig.params), static_cast<long long>(r.fig.macs),
                static_cast<long long>(r.fig.macs_all), r.fig.arena.total_bytes);
  }
  return Status::kOk;
}

}  // namespace

void add_info_command(CLI::App& app) {
  auto opts = std::make_shared<InfoOptions>();
  CLI::App* cmd = app.add_subcommand(
      "info", "Show a .dtq model, or a DeepTAM network (--arch): params, MACs, arena bytes");
  cmd->add_option("model", opts->model, "model file (.dtq); optional with --arch");
  cmd->add_option("--arch", opts->arch,
                  "DeepTAM network built in memory: tracking (three levels), tracking1, "
                  "tracking2, tracking3, mapping_fb, mapping_nb, mapping_refine");
  cmd->add_option("--width", opts->width, "width multiplier (with --arch)")->capture_default_str();
  cmd->add_option("--labels", opts->labels, "depth labels of the mapping nets (with --arch)")
      ->capture_default_str();
  cmd->add_option("--resolution", opts->resolution,
                  "WxH input size (with --arch; for tracking the level-3 size)");
  cmd->add_flag("--json", opts->json,
                "print JSON (keys params, macs, weight_bytes, arena_bytes, ...)");
  cmd->add_flag("-v,--verbose", opts->verbose, "also list every tensor");
  cmd->callback([opts]() {
    if (opts->arch.empty() && opts->model.empty()) {
      throw CLI::ValidationError("deeptam info", "give a MODEL.dtq or --arch NAME");
    }
    if (!opts->arch.empty() && !opts->model.empty()) {
      throw CLI::ValidationError("deeptam info", "give either a MODEL.dtq or --arch, not both");
    }
    // Every failure exits 1 (the message is printed where it happens).
    const Status s = opts->arch.empty() ? run_info(*opts) : run_arch_info(*opts);
    if (s != Status::kOk) throw CLI::RuntimeError(1);
  });
}

}  // namespace cli
}  // namespace deeptam
