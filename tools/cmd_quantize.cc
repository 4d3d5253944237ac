// deeptam quantize: float32 .dtq + calibration samples -> int8 .dtq, with a per-layer report.
//
//   deeptam quantize --model FLOAT.dtq --calib a.npz b.npz ... --out INT8.dtq
//                    [--method minmax|percentile|mse] [--percentile 99.99]
//                    [--keep-float LAYER,...] [--input-quant auto|per_tensor] [--report DIR]
//
// Each .npz holds one array per graph input, named like the input (numpy.savez(f, flow_input=a,
// depth_input=b)); an array may carry a leading batch of K samples (K x the input's elements).
// Every graph input must be present in every file. The --model-dir / --calib SEQ_DIR form of
// issue 7 needs the tracking and mapping pipelines: TODO(#7).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "quant/calibrate.h"
#include "quant/npz_reader.h"
#include "quant/quantize.h"
#include "quant/report.h"
#include "tools/commands.h"

namespace deeptam {
namespace tools {
namespace {

struct QuantizeCliOptions {
  std::string model, out, report, method = "minmax", input_quant = "auto";
  std::vector<std::string> calib;
  std::vector<std::string> keep_float;
  double percentile = 99.99;
};

void progress_bar(const char* stage, int done, int total) {
  const int width = 30;
  const int fill = total > 0 ? done * width / total : width;
  std::fprintf(stderr, "\r%-10s [%s%s] %d/%d", stage, std::string(static_cast<size_t>(fill), '#').c_str(),
               std::string(static_cast<size_t>(width - fill), ' ').c_str(), done, total);
  if (done >= total) std::fprintf(stderr, "\n");
}

// Appends the samples of one .npz file (one array per graph input, optionally batched).
bool load_samples(const quant::Graph& g, const std::string& path,
                  std::vector<quant::CalibSample>* out) {
  quant::NpzFile npz;
  std::string error;
  if (quant::read_npz(path, &npz, &error) != Status::kOk) {
    std::fprintf(stderr, "deeptam quantize: %s: %s\n", path.c_str(), error.c_str());
    return false;
  }
  int64_t batch = -1;
  std::vector<std::pair<std::string, std::vector<float>>> arrays;
  for (int32_t id : g.inputs) {
    const quant::GraphTensor& t = g.tensors[static_cast<size_t>(id)];
    std::vector<float> v;
    if (npz.get_float(t.name, &v, nullptr, &error) != Status::kOk) {
      std::fprintf(stderr, "deeptam quantize: %s: graph input '%s': %s\n", path.c_str(),
                   t.name.c_str(), error.c_str());
      return false;
    }
    const int64_t e = t.elements();
    const int64_t k = e > 0 ? static_cast<int64_t>(v.size()) / e : 0;
    if (k < 1 || k * e != static_cast<int64_t>(v.size()) || (batch >= 0 && k != batch)) {
      std::fprintf(stderr,
                   "deeptam quantize: %s: array '%s' has %zu values; the input needs a multiple "
                   "of %lld, with the same sample count for every input\n",
                   path.c_str(), t.name.c_str(), v.size(), static_cast<long long>(e));
      return false;
    }
    batch = k;
    arrays.emplace_back(t.name, std::move(v));
  }
  for (const std::string& name : npz.names) {
    bool used = false;
    for (const auto& a : arrays) used = used || a.first == name;
    if (!used) {
      std::fprintf(stderr, "deeptam quantize: %s: array '%s' is not a graph input\n", path.c_str(),
                   name.c_str());
      return false;
    }
  }
  for (int64_t s = 0; s < batch; ++s) {
    quant::CalibSample cs;
    for (const auto& a : arrays) {
      const size_t e = a.second.size() / static_cast<size_t>(batch);
      const auto begin = a.second.begin() + static_cast<std::ptrdiff_t>(e * static_cast<size_t>(s));
      cs.inputs[a.first].assign(begin, begin + static_cast<std::ptrdiff_t>(e));
    }
    out->push_back(std::move(cs));
  }
  return true;
}

int run_quantize(const QuantizeCliOptions& o) {
  quant::Graph g;
  std::string error;
  if (quant::graph_from_file(o.model, &g, &error) != Status::kOk) {
    std::fprintf(stderr, "deeptam quantize: %s\n", error.c_str());
    return 1;
  }
  quant::QuantizeOptions qo;
  if (!quant::parse_range_method(o.method, &qo.range.method)) {
    std::fprintf(stderr, "deeptam quantize: unknown --method '%s'\n", o.method.c_str());
    return 2;
  }
  qo.range.percentile = o.percentile;
  qo.keep_float = o.keep_float;
  qo.input_quant = o.input_quant == "per_tensor" ? quant::InputQuant::kPerTensor
                                                 : quant::InputQuant::kAuto;
  std::vector<quant::CalibSample> samples;
  for (const std::string& p : o.calib) {
    if (!load_samples(g, p, &samples)) return 1;
  }
  std::fprintf(stderr, "deeptam quantize: %s: %zu ops, %zu calibration samples from %zu files\n",
               o.model.c_str(), g.ops.size(), samples.size(), o.calib.size());
  quant::Calibration cal;
  quant::QuantizedModel q;
  if (quant::calibrate(g, samples, qo.range, &cal, &error, progress_bar) != Status::kOk ||
      quant::quantize_model(g, cal, qo, &q, &error) != Status::kOk) {
    std::fprintf(stderr, "\ndeeptam quantize: %s\n", error.c_str());
    return 1;
  }
  quant::DtqWriter w;
  if (quant::graph_to_writer(q.graph, &w, &error) != Status::kOk ||
      w.write_file(o.out, &error) != Status::kOk) {
    std::fprintf(stderr, "deeptam quantize: %s: %s\n", o.out.c_str(), error.c_str());
    return 1;
  }
  std::printf("wrote %s (method %s, %zu layers, %zu kept float)\n", o.out.c_str(),
              quant::range_method_name(qo.range.method), q.layers.size(), o.keep_float.size());
  if (!o.report.empty()) {
    quant::QuantReport r;
    if (quant::evaluate_quantization(g, q, samples, &r, &error, progress_bar) != Status::kOk ||
        quant::write_report(r, o.report, &error) != Status::kOk) {
      std::fprintf(stderr, "deeptam quantize: report: %s\n", error.c_str());
      return 1;
    }
    std::printf("%s", quant::report_text(r).c_str());
    std::printf("report: %s/report.txt, report.json, sqnr.svg\n", o.report.c_str());
  }
  return 0;
}

}  // namespace

void add_quantize_command(CLI::App& app) {
  auto opts = std::make_shared<QuantizeCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "quantize", "Calibrate a float32 .dtq on .npz samples and write the int8 .dtq");
  cmd->add_option("--model", opts->model, "float32 .dtq model")->required();
  cmd->add_option("--calib", opts->calib,
                  ".npz calibration files, one array per graph input named like the input")
      ->required();
  cmd->add_option("--out", opts->out, "int8 .dtq to write")->required();
  cmd->add_option("--method", opts->method, "range estimator: minmax | percentile | mse")
      ->capture_default_str();
  cmd->add_option("--percentile", opts->percentile, "percentile for --method percentile")
      ->capture_default_str();
  cmd->add_option("--keep-float", opts->keep_float, "layers (op names) kept in float32")
      ->delimiter(',');
  cmd->add_option("--input-quant", opts->input_quant,
                  "graph inputs: auto (per channel folded into the first conv where possible) "
                  "| per_tensor")
      ->capture_default_str();
  cmd->add_option("--report", opts->report, "folder for the per-layer SQNR report");
  cmd->callback([opts]() {
    const int rc = run_quantize(*opts);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace tools
}  // namespace deeptam
