// deeptam quantize: float32 .dtq + calibration samples -> int8 .dtq, with a per-layer report.
//
//   deeptam quantize --model FLOAT.dtq --calib a.npz b.npz ... --out INT8.dtq
//                    [--method percentile|mse|minmax] [--percentile 99.99]
//                    [--keep-float LAYER,...] [--input-quant auto|per_tensor] [--report DIR]
//
// Each .npz holds one array per graph input, named like the input (numpy.savez(f, flow_input=a,
// depth_input=b)); an array may carry a leading batch of K samples (K x the input's elements).
// Every graph input must be present in every file.
//
//   deeptam quantize --model-dir FLOAT_DIR --calib SEQ_DIR[:A:B]... --out INT8_DIR
//                    [--method percentile] [--report DIR] [--eval SEQ_DIR[:A:B]...]
//
// The default estimator is percentile (99.99 %): the best end-task figures on the trained
// deeptam-edge model (docs/quantization.md section 8, scripts/estimator_table.py).
//
// A whole model directory: the networks present, by the rules of `deeptam run`
// (cli/model_dir.h): tracking1..N.dtq (1-3 levels) and/or mapping_fb.dtq with mapping_nb.dtq
// and mapping_refine.dtq, or mapping_fb.dtq alone (fixed band only). The calibration
// samples are the inputs the networks receive while the float32 tracker (tracking-only,
// ground-truth-depth keyframes) and mapper (ground-truth poses) run over the sequences
// (quant/calibrate_pipeline.h). 7-Scenes RedKitchen frames 500-599 (acceptance) are refused.
// --report DIR writes DIR/<net>/report.* (per-layer SQNR) and the end-task comparison of the
// float32 pipeline with the int8 pipeline of every estimator (DIR/end_task.txt, .json, .png),
// on the --eval sequences (default: the calibration sequences), and every estimator's int8 models
// in DIR/models/<method>/. The mapping networks are written
// with an s8 main input (fb_input, nb_input, refine_input: make_graph_input_s8), so the mapper
// computes their cost volumes in fixed point straight into the input tensor (the int8 fast path);
// the end-task rows run these written models.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "cli/cli_util.h"
#include "cli/commands.h"
#include "cli/quant_pipeline.h"
#include "cli/status_exit.h"
#include "cli/stop_signal.h"
#include "quant/calibrate.h"
#include "quant/npz_reader.h"
#include "quant/quantize.h"
#include "quant/report.h"

namespace deeptam {
namespace cli {
namespace {

struct QuantizeCliOptions {
  std::string model, model_dir, out, report, method = "percentile", input_quant = "auto";
  std::vector<std::string> calib, eval;
  quant::PipelineOptions pipeline;
  std::vector<std::string> keep_float;
  double percentile = 99.99;
};

// quant::ProgressFn takes int counts.
void quant_progress(const char* stage, int done, int total) { progress_bar(stage, done, total); }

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

// Fills *qo from the options (the method was checked by the command).
quant::QuantizeOptions quantize_options(const QuantizeCliOptions& o) {
  quant::QuantizeOptions qo;
  static_cast<void>(quant::parse_range_method(o.method, &qo.range.method));
  qo.range.percentile = o.percentile;
  qo.keep_float = o.keep_float;
  qo.input_quant =
      o.input_quant == "per_tensor" ? quant::InputQuant::kPerTensor : quant::InputQuant::kAuto;
  return qo;
}

constexpr const char* kTool = "deeptam quantize";  // the prefix of its errors

// The same after a progress bar (which may have left its line open).
Status fail_after_progress(Status s, const std::string& msg) {
  std::fputc('\n', stderr);
  return fail(kTool, msg, s);
}

Status run_quantize(const QuantizeCliOptions& o) {
  quant::Graph g;
  std::string error;
  Status s = quant::graph_from_file(o.model, &g, &error);
  if (s != Status::kOk) return fail(kTool, error, s);
  const quant::QuantizeOptions qo = quantize_options(o);
  std::vector<quant::CalibSample> samples;
  for (const std::string& p : o.calib) {
    if (!load_samples(g, p, &samples)) return Status::kInvalidArgument;
  }
  std::fprintf(stderr, "deeptam quantize: %s: %zu ops, %zu calibration samples from %zu files\n",
               o.model.c_str(), g.ops.size(), samples.size(), o.calib.size());
  quant::Calibration cal;
  quant::QuantizedModel q;
  s = quant::calibrate(g, samples, qo.range, &cal, &error, quant_progress);
  if (s == Status::kOk) s = quant::quantize_model(g, cal, qo, &q, &error);
  if (s != Status::kOk) return fail_after_progress(s, error);
  quant::DtqWriter w;
  s = quant::graph_to_writer(q.graph, &w, &error);
  if (s == Status::kOk) s = w.write_file(o.out, &error);
  if (s != Status::kOk) return fail(kTool, o.out + ": " + error, s);
  std::printf("wrote %s (method %s, %zu layers, %zu kept float)\n", o.out.c_str(),
              quant::range_method_name(qo.range.method), q.layers.size(), o.keep_float.size());
  if (!o.report.empty()) {
    quant::QuantReport r;
    s = quant::evaluate_quantization(g, q, samples, &r, &error, quant_progress);
    if (s == Status::kOk) s = quant::write_report(r, o.report, &error);
    if (s != Status::kOk) return fail(kTool, "report: " + error, s);
    std::printf("%s", quant::report_text(r).c_str());
    std::printf("report: %s/report.txt, report.json, sqnr.svg\n", o.report.c_str());
  }
  return Status::kOk;
}

// ---- --model-dir: calibration through the float pipeline ----------------------------------

constexpr const char* kTrackingNames[3] = {"tracking1", "tracking2", "tracking3"};
constexpr const char* kMappingNames[3] = {"mapping_fb", "mapping_nb", "mapping_refine"};
constexpr quant::RangeMethod kAllMethods[3] = {
    quant::RangeMethod::kMinMax, quant::RangeMethod::kPercentile, quant::RangeMethod::kMse};

bool load_specs(const std::vector<std::string>& specs,
                std::vector<std::vector<quant::PipelineFrame>>* out) {
  for (const std::string& text : specs) {
    SequenceSpec spec;
    std::string error;
    out->emplace_back();
    if (!parse_sequence_spec(text, &spec, &error) ||
        !load_pipeline_frames(spec, &out->back(), &error)) {
      std::fprintf(stderr, "deeptam quantize: %s\n", error.c_str());
      return false;
    }
    std::fprintf(stderr, "deeptam quantize: %s: %zu frames\n", text.c_str(), out->back().size());
  }
  return true;
}

// One network: calibration (histograms kept so that every estimator can be applied) and the
// int8 model for each method in `methods`.
struct NetJob {
  std::string name;
  const quant::Graph* graph = nullptr;
  std::vector<quant::CalibSample> samples;
  quant::Calibration cal;
  quant::QuantizedModel q[3];  ///< by RangeMethod
  quant::Graph shipped[3];     ///< q[m].graph as written (mapping: s8 main input)
};

constexpr const char* kMappingInputs[3] = {"fb_input", "nb_input", "refine_input"};

// What --model-dir works on: the float networks, the pipeline options, the six jobs and the
// float32 results of the recording runs (the float end-task row when the evaluation sequences
// are the calibration ones).
struct DirRun {
  quant::Graph tracking[3], mapping[3];
  ModelDirNets nets;
  bool have_t = false, have_m = false;
  quant::PipelineOptions po;
  quant::QuantizeOptions qo;
  std::vector<NetJob> jobs = std::vector<NetJob>(6);
  std::vector<std::vector<quant::PipelineFrame>> calib;
  std::vector<std::vector<geometry::Se3>> float_poses;
  std::vector<std::vector<quant::MappedKeyframe>> float_depth;
};

// A stop (SIGINT, SIGTERM) is no error: the line "deeptam quantize: SIGTERM: stopped WHERE" is
// printed, the command returns kOk and exits with 128 + the signal.
bool stopped(const std::string& where) { return stopped_exit("deeptam quantize", where) != 0; }

// The float32 pipeline over the calibration sequences: every network's samples.
Status record_samples(DirRun* d) {
  std::string error;
  d->float_poses.resize(d->calib.size());
  d->float_depth.resize(d->calib.size());
  for (size_t c = 0; c < d->calib.size(); ++c) {
    const auto& frames = d->calib[c];
    std::vector<quant::CalibSample> t[3], m[3];
    Status s = Status::kOk;
    if (d->have_t) {
      s = quant::collect_tracking_samples(d->tracking, frames, d->po, t, &error, quant_progress,
                                          &d->float_poses[c]);
    }
    if (s == Status::kOk && d->have_m) {
      s = quant::collect_mapping_samples(d->mapping, frames, d->po, m, &error, quant_progress,
                                         &d->float_depth[c]);
    }
    if (s != Status::kOk) return fail_after_progress(s, "float pipeline: " + error);
    for (int i = 0; i < 3; ++i) {
      for (auto& x : t[i]) d->jobs[static_cast<size_t>(i)].samples.push_back(std::move(x));
      for (auto& x : m[i]) d->jobs[static_cast<size_t>(3 + i)].samples.push_back(std::move(x));
    }
    if (stopped("during calibration (" + std::to_string(c + 1) + " of " +
                std::to_string(d->calib.size()) + " sequences); no model written")) {
      return Status::kOk;
    }
  }
  return Status::kOk;
}

// One network: calibration, the int8 model of --method (of every estimator when `compare`),
// the written .dtq and, when `compare`, its per-layer report.
Status quantize_job(const QuantizeCliOptions& o, const quant::QuantizeOptions& qo, size_t ji,
                    bool compare, NetJob* j) {
  std::string error;
  std::fprintf(stderr, "deeptam quantize: %s: %zu ops, %zu calibration samples\n", j->name.c_str(),
               j->graph->ops.size(), j->samples.size());
  quant::RangeOptions ro = qo.range;
  if (compare) ro.method = quant::RangeMethod::kMse;  // any histogram method: histograms kept
  Status s = quant::calibrate(*j->graph, j->samples, ro, &j->cal, &error, quant_progress);
  if (s != Status::kOk) return fail_after_progress(s, j->name + ": " + error);
  for (quant::RangeMethod m : kAllMethods) {
    if (!compare && m != qo.range.method) continue;
    const int mi = static_cast<int>(m);
    quant::QuantizeOptions mo = qo;
    mo.range.method = m;
    s = quant::quantize_model(*j->graph, j->cal, mo, &j->q[mi], &error);
    if (s != Status::kOk) {
      return fail(kTool, j->name + " (" + quant::range_method_name(m) + "): " + error, s);
    }
    // Mapping: the s8 main input (the mapper's fixed-point cost volume) in every written /
    // evaluated model; q.graph itself keeps the float input for the per-layer report.
    j->shipped[mi] = j->q[mi].graph;
    if (ji >= 3 && !quant::make_graph_input_s8(&j->shipped[mi], kMappingInputs[ji - 3])) {
      return fail(kTool, j->name + ": no quantize op after " + kMappingInputs[ji - 3],
                  Status::kInvalidArgument);
    }
  }
  const quant::QuantizedModel& q = j->q[static_cast<int>(qo.range.method)];
  quant::DtqWriter w;
  const std::string path = o.out + "/" + j->name + ".dtq";
  s = quant::graph_to_writer(j->shipped[static_cast<int>(qo.range.method)], &w, &error);
  if (s == Status::kOk) s = w.write_file(path, &error);
  if (s != Status::kOk) return fail(kTool, path + ": " + error, s);
  std::printf("wrote %s (method %s, %zu layers)\n", path.c_str(),
              quant::range_method_name(qo.range.method), q.layers.size());
  if (!compare) return Status::kOk;
  quant::QuantReport r;
  s = quant::evaluate_quantization(*j->graph, q, j->samples, &r, &error, quant_progress);
  if (s == Status::kOk) s = quant::write_report(r, o.report + "/" + j->name, &error);
  if (s != Status::kOk) return fail(kTool, j->name + " report: " + error, s);
  std::printf("%s: min output SQNR %.2f dB over %zu layers (%s/%s/report.txt)\n", j->name.c_str(),
              r.min_output_sqnr_db(), r.layers.size(), o.report.c_str(), j->name.c_str());
  return Status::kOk;
}

// Every estimator's int8 folder, as it would be written with --method (REPORT/models/<method>/),
// so that the end task can also be measured with `deeptam run` (scripts/estimator_table.py).
Status write_estimator_models(const QuantizeCliOptions& o, const DirRun& d) {
  std::string error;
  for (quant::RangeMethod m : kAllMethods) {
    const std::string dir = o.report + "/models/" + quant::range_method_name(m);
    if (!make_output_dir("deeptam quantize", dir)) return Status::kDeviceError;
    for (const NetJob& j : d.jobs) {
      if (j.graph == nullptr) continue;
      quant::DtqWriter w;
      const std::string path = dir + "/" + j.name + ".dtq";
      Status s = quant::graph_to_writer(j.shipped[static_cast<int>(m)], &w, &error);
      if (s == Status::kOk) s = w.write_file(path, &error);
      if (s != Status::kOk) return fail(kTool, path + ": " + error, s);
    }
  }
  return Status::kOk;
}

// The end-task row of the float32 pipeline (v < 0) or of estimator kAllMethods[v]: frame-
// weighted (RPE) and keyframe-weighted (depth) means over the evaluation sequences.
Status end_task_total(const std::vector<std::vector<quant::PipelineFrame>>& eval, bool reuse, int v,
                      DirRun* d, quant::EndTaskFigures* total) {
  std::string error;
  total->model = v < 0 ? "float32" : quant::range_method_name(kAllMethods[v]);
  for (size_t e = 0; e < eval.size(); ++e) {
    quant::Graph t[3], m[3];
    for (int i = 0; i < 3; ++i) {
      t[i] = v < 0 ? d->tracking[i] : d->jobs[static_cast<size_t>(i)].shipped[v];
      m[i] = v < 0 ? d->mapping[i] : d->jobs[static_cast<size_t>(3 + i)].shipped[v];
    }
    std::vector<geometry::Se3> poses;
    std::vector<quant::MappedKeyframe> depth;
    quant::EndTaskFigures row;
    std::vector<geometry::Se3>& fp = d->float_poses[e];
    std::vector<quant::MappedKeyframe>& fd = d->float_depth[e];
    const bool ok =
        v < 0 && reuse
            ? end_task_figures(eval[e], fp, fd, nullptr, nullptr, &row, &error)
            : end_task_row(d->have_t ? t : nullptr, d->have_m ? m : nullptr, eval[e], d->po,
                           v < 0 ? nullptr : &fp, v < 0 ? nullptr : &fd, &row, v < 0 ? &fp : &poses,
                           v < 0 ? &fd : &depth, &error, quant_progress);
    if (!ok) {
      return fail_after_progress(Status::kInvalidArgument,
                                 "end task (" + total->model + "): " + error);
    }
    const double fw = static_cast<double>(row.frames), kw = static_cast<double>(row.keyframes);
    total->has_tracking = row.has_tracking;
    total->has_mapping = row.has_mapping;
    total->rpe_trans_m += fw * row.rpe_trans_m;
    total->rpe_rot_deg += fw * row.rpe_rot_deg;
    total->rpe_trans_vs_float_m += fw * row.rpe_trans_vs_float_m;
    total->rpe_rot_vs_float_deg += fw * row.rpe_rot_vs_float_deg;
    total->depth_l1_rel += kw * row.depth_l1_rel;
    total->depth_l1_rel_vs_float += kw * row.depth_l1_rel_vs_float;
    total->frames += row.frames;
    total->keyframes += row.keyframes;
  }
  const double fw = total->frames > 0 ? static_cast<double>(total->frames) : 1.0;
  const double kw = total->keyframes > 0 ? static_cast<double>(total->keyframes) : 1.0;
  total->rpe_trans_m /= fw;
  total->rpe_rot_deg /= fw;
  total->rpe_trans_vs_float_m /= fw;
  total->rpe_rot_vs_float_deg /= fw;
  total->depth_l1_rel /= kw;
  total->depth_l1_rel_vs_float /= kw;
  return Status::kOk;
}

// The end task: float32 and each estimator over the evaluation sequences (default: the
// calibration ones, whose float32 results the recording runs already hold), printed and
// written to REPORT/end_task.{txt,json,png}.
Status end_task_report(const QuantizeCliOptions& o, DirRun* d) {
  std::vector<std::vector<quant::PipelineFrame>> eval;
  const bool reuse = o.eval.empty();
  if (reuse) {
    eval = std::move(d->calib);
  } else if (!load_specs(o.eval, &eval)) {
    return Status::kInvalidArgument;
  }
  d->float_poses.resize(eval.size());
  d->float_depth.resize(eval.size());
  std::vector<quant::EndTaskFigures> rows;
  for (int v = -1; v < 3; ++v) {
    quant::EndTaskFigures total;
    DEEPTAM_RETURN_IF_ERROR(end_task_total(eval, reuse, v, d, &total));
    rows.push_back(total);
  }
  const std::string text = quant::end_task_text(rows);
  std::printf("%s", text.c_str());
  FILE* ft = std::fopen((o.report + "/end_task.txt").c_str(), "w");
  FILE* fj = std::fopen((o.report + "/end_task.json").c_str(), "w");
  const bool ok = ft != nullptr && fj != nullptr && std::fputs(text.c_str(), ft) >= 0 &&
                  std::fputs(quant::end_task_json(rows).c_str(), fj) >= 0;
  if (ft != nullptr) std::fclose(ft);
  if (fj != nullptr) std::fclose(fj);
  if (!ok || !write_end_task_png(o.report + "/end_task.png", rows)) {
    return fail(kTool, "cannot write " + o.report + "/end_task.*", Status::kDeviceError);
  }
  std::printf(
      "report: %s/<net>/report.{txt,json}, sqnr.svg; %s/end_task.{txt,json,png}; "
      "%s/models/<method>/ (every estimator's int8 models)\n",
      o.report.c_str(), o.report.c_str(), o.report.c_str());
  return Status::kOk;
}

Status run_quantize_dir(const QuantizeCliOptions& o) {
  auto d = std::make_unique<DirRun>();
  std::string error;
  if (!load_model_dir(o.model_dir, d->tracking, d->mapping, &d->nets, &error)) {
    return fail(kTool, error, Status::kInvalidArgument);
  }
  d->have_t = d->nets.tracking_levels > 0;
  d->have_m = d->nets.mapping;
  if (!make_output_dir("deeptam quantize", o.out) ||
      (!o.report.empty() && !make_output_dir("deeptam quantize", o.report))) {
    return Status::kDeviceError;
  }
  d->po = o.pipeline;
  d->nets.apply(&d->po);
  std::fprintf(stderr, "deeptam quantize: %s: %d tracking level(s), mapping %s\n",
               o.model_dir.c_str(), d->nets.tracking_levels,
               !d->have_m                ? "none"
               : d->nets.fixed_band_only ? "fixed band only"
                                         : "fb + nb + refine");
  d->qo = quantize_options(o);
  if (!load_specs(o.calib, &d->calib)) return Status::kInvalidArgument;
  for (int i = 0; i < 3; ++i) {
    d->jobs[static_cast<size_t>(i)].name = kTrackingNames[i];
    d->jobs[static_cast<size_t>(i)].graph = d->nets.has(i) ? &d->tracking[i] : nullptr;
    d->jobs[static_cast<size_t>(3 + i)].name = kMappingNames[i];
    d->jobs[static_cast<size_t>(3 + i)].graph = d->nets.has(3 + i) ? &d->mapping[i] : nullptr;
  }
  DEEPTAM_RETURN_IF_ERROR(record_samples(d.get()));
  if (stop_signal() != 0) return Status::kOk;
  // With --report every estimator is built for the end-task comparison; else only --method.
  const bool compare = !o.report.empty();
  for (size_t ji = 0; ji < d->jobs.size(); ++ji) {
    NetJob& j = d->jobs[ji];
    if (j.graph == nullptr) continue;
    if (stopped("before " + j.name + "; the models written so far in " + o.out + " are whole")) {
      return Status::kOk;
    }
    DEEPTAM_RETURN_IF_ERROR(quantize_job(o, d->qo, ji, compare, &j));
  }
  if (!compare) return Status::kOk;
  DEEPTAM_RETURN_IF_ERROR(write_estimator_models(o, *d));
  return end_task_report(o, d.get());
}

}  // namespace

void add_quantize_command(CLI::App& app) {
  auto opts = std::make_shared<QuantizeCliOptions>();
  CLI::App* cmd =
      app.add_subcommand("quantize",
                         "Calibrate float32 models (one .dtq on .npz samples, or a model directory "
                         "through the float pipeline on sequences) and write int8 models");
  CLI::Option* model = cmd->add_option("--model", opts->model, "float32 .dtq model");
  CLI::Option* dir = cmd->add_option("--model-dir", opts->model_dir,
                                     "float32 model directory (tracking1[-3], "
                                     "mapping_fb[/nb/refine])");
  model->excludes(dir);
  cmd->add_option("--calib", opts->calib,
                  "--model: .npz files, one array per graph input named like the input; "
                  "--model-dir: sequences SEQ_DIR[:A:B] (TUM or 7-Scenes layout)")
      ->required();
  cmd->add_option("--out", opts->out, "int8 .dtq to write (--model-dir: a directory)")->required();
  cmd->add_option("--eval", opts->eval,
                  "--model-dir --report: sequences of the end-task comparison (default: --calib)");
  cmd->add_option("--tracking-every", opts->pipeline.tracking_sample_every,
                  "--model-dir: record the tracking inputs of every k-th frame")
      ->capture_default_str();
  cmd->add_option("--keyframe-every", opts->pipeline.keyframe_every,
                  "--model-dir: mapping keyframe every k frames (mapped from the frames between)")
      ->capture_default_str();
  cmd->add_option("--nb-iterations", opts->pipeline.nb_iterations,
                  "--model-dir: narrow-band iterations per keyframe")
      ->capture_default_str();
  cmd->add_option("--method", opts->method, "range estimator: percentile | mse | minmax")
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
    if (opts->model.empty() == opts->model_dir.empty()) {
      std::fprintf(stderr, "deeptam quantize: give --model FILE.dtq or --model-dir DIR\n");
      throw CLI::RuntimeError(2);
    }
    quant::RangeMethod method;
    if (!quant::parse_range_method(opts->method, &method)) {
      std::fprintf(stderr, "deeptam quantize: unknown --method '%s'\n", opts->method.c_str());
      throw CLI::RuntimeError(2);
    }
    install_stop_handler();  // SIGINT / SIGTERM: stop between sequences and networks
    const Status s = opts->model_dir.empty() ? run_quantize(*opts) : run_quantize_dir(*opts);
    if (s != Status::kOk) throw CLI::RuntimeError(1);
    if (stop_signal() != 0) throw CLI::RuntimeError(stop_exit_code(stop_signal()));
  });
}

}  // namespace cli
}  // namespace deeptam
