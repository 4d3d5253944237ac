// deeptam info MODEL.dtq [--json]: ops, tensors, parameters, MACs, weight and arena bytes.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>

#include "deeptam/dispatch.h"
#include "deeptam/engine.h"
#include "deeptam/model.h"
#include "deeptam/model_stats.h"
#include "tools/commands.h"
#include "tools/mapped_file.h"

namespace deeptam {
namespace tools {
namespace {

struct InfoOptions {
  std::string model;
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

}  // namespace

void add_info_command(CLI::App& app) {
  auto opts = std::make_shared<InfoOptions>();
  CLI::App* cmd = app.add_subcommand("info", "Show a .dtq model: ops, tensors, params, MACs, arena bytes");
  cmd->add_option("model", opts->model, "model file (.dtq)")->required();
  cmd->add_flag("--json", opts->json, "print JSON (keys params, macs, weight_bytes, arena_bytes, ...)");
  cmd->add_flag("-v,--verbose", opts->verbose, "also list every tensor");
  cmd->callback([opts]() {
    const int rc = run_info(*opts);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace tools
}  // namespace deeptam
