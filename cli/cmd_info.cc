// deeptam info MODEL.dtq [--json]: ops, tensors, parameters, MACs, weight and arena bytes.
// deeptam info --arch NAME [--width W --labels L --resolution WxH] [--json]: the same figures
// for a DeepTAM network built in memory (quant/deeptam_graphs.h): params = every checkpoint
// parameter (unused heads included), macs = MACs needed at inference (unused heads pruned).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/engine.h"
#include "deeptam/model.h"
#include "deeptam/model_stats.h"
#include "quant/deeptam_graphs.h"
#include "cli/commands.h"
#include "cli/mapped_file.h"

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

std::string json_escape(const char* s) {
  std::string out;
  for (; *s != '\0'; ++s) {
    const char c = *s;
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += c;
    }
  }
  return out;
}

std::string dims_string(const TensorInfo& t) {
  std::string s = "[";
  for (int i = 0; i < t.rank; ++i) s += (i ? "," : "") + std::to_string(t.dims[i]);
  return s + "]";
}

int run_info(const InfoOptions& o) {
  MappedFile file;
  std::string error;
  if (file.open(o.model, &error) != Status::kOk) {
    std::fprintf(stderr, "deeptam info: %s\n", error.c_str());
    return 1;
  }
  ModelView model;
  ErrorInfo err;
  if (ModelView::parse(file.data(), file.size(), &model, &err) != Status::kOk) {
    std::fprintf(stderr, "deeptam info: %s: %s: %s\n", o.model.c_str(),
                 status_string(err.status()), err.message());
    return 1;
  }
  const ModelStats stats = model_stats(model);
  const KernelTable& kernels = default_kernels();
  EngineOptions options;
  ArenaRequirements req;
  ErrorInfo plan_err;
  const Status ps = required_arena_bytes(model, kernels, kernels.runnable, options, &req, &plan_err);
  if (ps != Status::kOk) {
    std::fprintf(stderr, "deeptam info: %s: cannot plan: %s\n", o.model.c_str(), plan_err.message());
    return 1;
  }
  const double frag = req.live_lower_bound_bytes > 0
                          ? static_cast<double>(req.scratch_bytes) /
                                static_cast<double>(req.live_lower_bound_bytes)
                          : 1.0;
  if (o.json) {
    std::printf("{\n  \"file\": \"%s\",\n  \"version\": \"%u.%u\",\n", json_escape(o.model.c_str()).c_str(),
                model.version_major(), model.version_minor());
    std::printf("  \"params\": %lld,\n  \"macs\": %lld,\n  \"weight_bytes\": %lld,\n",
                static_cast<long long>(stats.params), static_cast<long long>(stats.macs),
                static_cast<long long>(stats.weight_bytes));
    std::printf("  \"arena_bytes\": %zu,\n  \"arena_persistent_bytes\": %zu,\n"
                "  \"arena_scratch_bytes\": %zu,\n  \"arena_live_lower_bound_bytes\": %zu,\n"
                "  \"arena_fragmentation\": %.4f,\n",
                req.total_bytes, req.persistent_bytes, req.scratch_bytes,
                req.live_lower_bound_bytes, frag);
    std::printf("  \"num_tensors\": %d,\n  \"num_ops\": %d,\n  \"meta\": {", model.num_tensors(),
                model.num_ops());
    for (int32_t i = 0; i < model.num_meta(); ++i) {
      const char* k = nullptr;
      const char* v = nullptr;
      model.meta_at(i, &k, &v);
      std::printf("%s\n    \"%s\": \"%s\"", i ? "," : "", json_escape(k).c_str(), json_escape(v).c_str());
    }
    std::printf("%s},\n  \"ops\": [", model.num_meta() ? "\n  " : "");
    for (int32_t i = 0; i < model.num_ops(); ++i) {
      const OpInfo op = model.op(i);
      std::printf("%s\n    {\"name\": \"%s\", \"type\": \"%s\", \"macs\": %lld, \"params\": %lld}",
                  i ? "," : "", json_escape(op.name).c_str(), op_type_name(op.type),
                  static_cast<long long>(op_macs(model, i)),
                  static_cast<long long>(op_params(model, i)));
    }
    std::printf("\n  ]\n}\n");
    return 0;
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
              req.total_bytes, req.persistent_bytes, req.scratch_bytes,
              req.live_lower_bound_bytes, frag);
  std::printf("\n%-4s %-40s %-15s %14s %10s\n", "#", "op", "type", "MACs", "params");
  for (int32_t i = 0; i < model.num_ops(); ++i) {
    const OpInfo op = model.op(i);
    std::printf("%-4d %-40s %-15s %14lld %10lld\n", i, op.name, op_type_name(op.type),
                static_cast<long long>(op_macs(model, i)),
                static_cast<long long>(op_params(model, i)));
  }
  if (o.verbose) {
    std::printf("\n%-4s %-40s %-5s %-20s %-8s %s\n", "#", "tensor", "dtype", "dims", "kind", "quant");
    for (int32_t t = 0; t < model.num_tensors(); ++t) {
      const TensorInfo ti = model.tensor(t);
      std::printf("%-4d %-40s %-5s %-20s %-8s ", t, ti.name, dtype_name(ti.dtype),
                  dims_string(ti).c_str(), ti.is_constant ? "const" : "act");
      if (ti.quant.count == 1) {
        std::printf("scale %.6g zp %d\n", static_cast<double>(ti.quant.scale[0]), ti.quant.zero_point[0]);
      } else if (ti.quant.count > 1) {
        std::printf("per-channel (%d, axis %d)\n", ti.quant.count, ti.quant.axis);
      } else {
        std::printf("-\n");
      }
    }
  }
  return 0;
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

std::string fig_json(const ArchRow& r, const char* indent) {
  const quant::NetworkFigures& f = r.fig;
  const double frag = f.arena.live_lower_bound_bytes > 0
                          ? static_cast<double>(f.arena.scratch_bytes) /
                                static_cast<double>(f.arena.live_lower_bound_bytes)
                          : 1.0;
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "%s\"arch\": \"%s\",\n%s\"resolution\": \"%s\",\n%s\"params\": %lld,\n"
                "%s\"macs\": %lld,\n%s\"macs_all\": %lld,\n%s\"params_needed\": %lld,\n"
                "%s\"num_ops\": %d,\n%s\"arena_bytes\": %zu,\n%s\"arena_persistent_bytes\": %zu,\n"
                "%s\"arena_scratch_bytes\": %zu,\n%s\"arena_live_lower_bound_bytes\": %zu,\n"
                "%s\"arena_fragmentation\": %.4f",
                indent, r.arch.c_str(), indent, r.resolution.c_str(), indent,
                static_cast<long long>(f.params), indent, static_cast<long long>(f.macs), indent,
                static_cast<long long>(f.macs_all), indent,
                static_cast<long long>(f.params_needed), indent, f.num_ops, indent,
                f.arena.total_bytes, indent, f.arena.persistent_bytes, indent,
                f.arena.scratch_bytes, indent, f.arena.live_lower_bound_bytes, indent, frag);
  return buf;
}

int run_arch_info(const InfoOptions& o) {
  static const char* const kArchs[] = {"tracking",   "tracking1",  "tracking2",     "tracking3",
                                       "mapping_fb", "mapping_nb", "mapping_refine"};
  bool known = false;
  for (const char* a : kArchs) known = known || o.arch == a;
  if (!known) {
    std::fprintf(stderr,
                 "deeptam info: unknown --arch '%s' (tracking, tracking1, tracking2, tracking3, "
                 "mapping_fb, mapping_nb, mapping_refine)\n",
                 o.arch.c_str());
    return 1;
  }
  int w = 0, h = 0;
  if (!o.resolution.empty() && !parse_resolution(o.resolution, &w, &h)) {
    std::fprintf(stderr, "deeptam info: --resolution '%s' is not WxH\n", o.resolution.c_str());
    return 1;
  }
  std::vector<ArchRow> rows;
  std::vector<quant::NetConfig> configs;
  if (o.arch == "tracking") {
    // --resolution is the level-3 (full) size; levels 2 and 1 are its halves and quarters.
    if (w != 0 && (w % 4 != 0 || h % 4 != 0)) {
      std::fprintf(stderr, "deeptam info: tracking --resolution must be divisible by 4\n");
      return 1;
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
    if (quant::measure_network(c, &row.fig, &error) != Status::kOk) {
      std::fprintf(stderr, "deeptam info: %s\n", error.c_str());
      return 1;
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
      std::printf("{\n%s,\n  \"width\": %g,\n  \"labels\": %d\n}\n", fig_json(rows[0], "  ").c_str(),
                  o.width, mapping ? o.labels : 0);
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
    return 0;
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
    std::printf("{\n  \"arch\": \"tracking\",\n  \"width\": %g,\n  \"params\": %lld,\n"
                "  \"macs\": %lld,\n  \"macs_all\": %lld,\n  \"params_needed\": %lld,\n"
                "  \"arena_bytes\": %zu,\n  \"levels\": [",
                o.width, static_cast<long long>(total.params), static_cast<long long>(total.macs),
                static_cast<long long>(total.macs_all),
                static_cast<long long>(total.params_needed), total.arena.total_bytes);
    for (size_t i = 0; i < rows.size(); ++i) {
      std::printf("%s\n    {\n%s\n    }", i ? "," : "", fig_json(rows[i], "      ").c_str());
    }
    std::printf("\n  ]\n}\n");
    return 0;
  }
  std::printf("arch         tracking (width %g), one iteration of the three levels\n", o.width);
  std::printf("params       %lld (every checkpoint parameter)\nmacs         %lld needed (%lld "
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
  return 0;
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
  cmd->add_flag("--json", opts->json, "print JSON (keys params, macs, weight_bytes, arena_bytes, ...)");
  cmd->add_flag("-v,--verbose", opts->verbose, "also list every tensor");
  cmd->callback([opts]() {
    if (opts->arch.empty() && opts->model.empty()) {
      throw CLI::ValidationError("deeptam info", "give a MODEL.dtq or --arch NAME");
    }
    if (!opts->arch.empty() && !opts->model.empty()) {
      throw CLI::ValidationError("deeptam info", "give either a MODEL.dtq or --arch, not both");
    }
    const int rc = opts->arch.empty() ? run_info(*opts) : run_arch_info(*opts);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace cli
}  // namespace deeptam
