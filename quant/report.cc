#include "quant/report.h"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "host/io/json_out.h"

namespace deeptam {
namespace quant {
namespace {

constexpr double kExactSqnr = 200.0;

Status fail(std::string* error, const std::string& msg) {
  if (error != nullptr) *error = msg;
  return Status::kInvalidArgument;
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// Report figures: nine significant digits, a float's full precision.
io::Json nine_digits(double v) { return io::json_number(v, "%.9g"); }

std::string xml_str(const std::string& s) {
  std::string r;
  for (char c : s) {
    if (c == '<')
      r += "&lt;";
    else if (c == '>')
      r += "&gt;";
    else if (c == '&')
      r += "&amp;";
    else
      r += c;
  }
  return r;
}

}  // namespace

const LayerReport* QuantReport::find(const std::string& op_name) const {
  for (const LayerReport& l : layers) {
    if (l.quant.op_name == op_name) return &l;
  }
  return nullptr;
}

double QuantReport::min_output_sqnr_db() const {
  double m = kExactSqnr;
  for (const LayerReport& l : layers) {
    if (l.is_output) m = std::min(m, l.sqnr_db);
  }
  return m;
}

Status evaluate_quantization(const Graph& f, const QuantizedModel& qm,
                             const std::vector<CalibSample>& samples, QuantReport* out,
                             std::string* error, const ProgressFn& progress) {
  if (samples.empty()) return fail(error, "no samples");
  const Graph fo = with_all_activations_as_outputs(f);
  const Graph qo = with_all_activations_as_outputs(qm.graph);
  GraphRunner fr, qr;
  std::string why;
  if (fr.load(fo, &why) != Status::kOk) return fail(error, "float model: " + why);
  if (qr.load(qo, &why) != Status::kOk) return fail(error, "int8 model: " + why);
  // Output slot of each layer's tensor in both observation models.
  const auto slot = [](const Graph& g, const std::string& name) {
    for (size_t k = 0; k < g.outputs.size(); ++k) {
      if (g.tensors[static_cast<size_t>(g.outputs[k])].name == name) return static_cast<int>(k);
    }
    return -1;
  };
  std::vector<int> fs, qs;
  QuantReport r;
  r.method = range_method_name(qm.method);
  r.num_samples = static_cast<int32_t>(samples.size());
  for (const LayerQuantInfo& l : qm.layers) {
    fs.push_back(slot(fo, l.float_tensor));
    qs.push_back(slot(qo, l.int8_tensor));
    if (fs.back() < 0 || qs.back() < 0) {
      return fail(error, "layer '" + l.op_name + "': tensor not found in both models");
    }
    LayerReport lr;
    lr.quant = l;
    for (int32_t t : f.outputs)
      lr.is_output = lr.is_output || f.tensors[static_cast<size_t>(t)].name == l.float_tensor;
    r.layers.push_back(lr);
  }
  std::vector<double> sig(r.layers.size(), 0.0), noise(r.layers.size(), 0.0);
  int done = 0;
  for (const CalibSample& s : samples) {
    DEEPTAM_RETURN_IF_ERROR(check_sample(f, s, error));
    std::vector<const void*> fin, qin;
    for (int32_t id : f.inputs)
      fin.push_back(s.inputs.at(f.tensors[static_cast<size_t>(id)].name).data());
    for (int32_t id : qm.graph.inputs) {
      const auto it = s.inputs.find(qm.graph.tensors[static_cast<size_t>(id)].name);
      if (it == s.inputs.end()) return fail(error, "int8 model input missing from the sample");
      qin.push_back(it->second.data());
    }
    std::vector<std::vector<float>> fa, qa;
    if (fr.run(fin, &fa, &why) != Status::kOk) return fail(error, "float model: " + why);
    if (qr.run(qin, &qa, &why) != Status::kOk) return fail(error, "int8 model: " + why);
    for (size_t k = 0; k < r.layers.size(); ++k) {
      const std::vector<float>& a = fa[static_cast<size_t>(fs[k])];
      const std::vector<float>& b = qa[static_cast<size_t>(qs[k])];
      if (a.size() != b.size())
        return fail(error, "layer '" + r.layers[k].quant.op_name + "': sizes differ");
      for (size_t i = 0; i < a.size(); ++i) {
        const double x = a[i], e = x - static_cast<double>(b[i]);
        sig[k] += x * x;
        noise[k] += e * e;
        r.layers[k].max_abs_error = std::max(r.layers[k].max_abs_error, std::fabs(e));
      }
      r.layers[k].elements += static_cast<int64_t>(a.size());
    }
    if (progress) progress("evaluate", ++done, static_cast<int>(samples.size()));
  }
  for (size_t k = 0; k < r.layers.size(); ++k) {
    double db = kExactSqnr;
    if (noise[k] > 0.0) db = sig[k] > 0.0 ? 10.0 * std::log10(sig[k] / noise[k]) : -kExactSqnr;
    r.layers[k].sqnr_db = std::min(db, kExactSqnr);
  }
  *out = std::move(r);
  return Status::kOk;
}

std::string report_text(const QuantReport& r) {
  std::string s = "quantization report: method " + r.method + ", " + std::to_string(r.num_samples) +
                  " samples\n";
  char line[512];
  std::snprintf(line, sizeof line, "%-52s %-10s %8s %10s %10s %10s %10s %6s %10s %10s %s\n",
                "layer", "op", "SQNR dB", "obs_min", "obs_max", "clip_lo", "clip_hi", "zp", "scale",
                "|w|max", "");
  s += line;
  for (const LayerReport& l : r.layers) {
    const LayerQuantInfo& q = l.quant;
    const double wmax =
        q.has_weights ? std::max(std::fabs(q.weight_min), std::fabs(q.weight_max)) : 0.0;
    std::string flags = q.kept_float ? "float32" : (q.int8_output ? "" : "f32-out");
    if (l.is_output) flags += flags.empty() ? "output" : ",output";
    std::snprintf(line, sizeof line,
                  "%-52.52s %-10.10s %8.2f %10.4g %10.4g %10.4g %10.4g %6d %10.4g %10s %s\n",
                  q.op_name.c_str(), op_type_name(q.type), l.sqnr_db, q.observed_min,
                  q.observed_max, q.range_lo, q.range_hi, q.zero_point,
                  static_cast<double>(q.scale), q.has_weights ? fmt("%.4g", wmax).c_str() : "-",
                  flags.c_str());
    s += line;
  }
  s += "min output SQNR " + fmt("%.2f", r.min_output_sqnr_db()) + " dB\n";
  return s;
}

std::string report_json(const QuantReport& r) {
  io::Json layers = io::Json::array();
  for (const LayerReport& l : r.layers) {
    const LayerQuantInfo& q = l.quant;
    io::Json j = {{"name", q.op_name},
                  {"op", op_type_name(q.type)},
                  {"tensor", q.float_tensor},
                  {"int8_tensor", q.int8_tensor},
                  {"kept_float", q.kept_float},
                  {"int8_output", q.int8_output},
                  {"is_output", l.is_output},
                  {"sqnr_db", nine_digits(l.sqnr_db)},
                  {"max_abs_error", nine_digits(l.max_abs_error)},
                  {"elements", l.elements},
                  {"observed_min", nine_digits(q.observed_min)},
                  {"observed_max", nine_digits(q.observed_max)},
                  {"range_lo", nine_digits(q.range_lo)},
                  {"range_hi", nine_digits(q.range_hi)},
                  {"scale", nine_digits(static_cast<double>(q.scale))},
                  {"zero_point", q.zero_point}};
    if (q.has_weights) {
      j["weight_min"] = nine_digits(q.weight_min);
      j["weight_max"] = nine_digits(q.weight_max);
      j["weight_scale_min"] = nine_digits(q.weight_scale_min);
      j["weight_scale_max"] = nine_digits(q.weight_scale_max);
      j["dead_channels"] = q.dead_channels;
    }
    layers.push_back(std::move(j));
  }
  return io::json_document({{"method", r.method},
                            {"num_samples", r.num_samples},
                            {"min_output_sqnr_db", nine_digits(r.min_output_sqnr_db())},
                            {"layers", std::move(layers)}});
}

std::string report_svg(const QuantReport& r) {
  const int bar = 14, left = 380, width = 900, top = 30;
  const int height = top + bar * static_cast<int>(r.layers.size()) + 30;
  double vmax = 10.0;
  for (const LayerReport& l : r.layers) vmax = std::max(vmax, std::min(l.sqnr_db, 80.0));
  const double px = (width - left - 60) / vmax;
  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + std::to_string(width) +
                  "\" height=\"" + std::to_string(height) +
                  "\" font-family=\"monospace\" font-size=\"10\">\n";
  s += "<text x=\"10\" y=\"18\" font-size=\"13\">per-layer SQNR (dB), int8 vs float32, method " +
       xml_str(r.method) + "</text>\n";
  for (size_t i = 0; i < r.layers.size(); ++i) {
    const LayerReport& l = r.layers[i];
    const int y = top + bar * static_cast<int>(i);
    const double v = std::max(0.0, std::min(l.sqnr_db, 80.0));
    const char* color = l.quant.kept_float ? "#999999" : (l.sqnr_db < 20.0 ? "#d62728" : "#1f77b4");
    s += "<text x=\"" + std::to_string(left - 5) + "\" y=\"" + std::to_string(y + 10) +
         "\" text-anchor=\"end\">" + xml_str(l.quant.op_name) + "</text>";
    s += "<rect x=\"" + std::to_string(left) + "\" y=\"" + std::to_string(y + 1) + "\" width=\"" +
         fmt("%.1f", v * px) + "\" height=\"" + std::to_string(bar - 3) + "\" fill=\"" + color +
         "\"/>";
    s += "<text x=\"" + fmt("%.1f", left + v * px + 4) + "\" y=\"" + std::to_string(y + 10) +
         "\">" + fmt("%.1f", l.sqnr_db) + "</text>\n";
  }
  return s + "</svg>\n";
}

double end_task_score(const EndTaskFigures& row, const EndTaskFigures& f) {
  double s = 0;
  const auto ratio = [](double a, double b) { return a / std::max(b, 1e-12); };
  if (row.has_tracking && f.has_tracking) s += ratio(row.rpe_trans_vs_float_m, f.rpe_trans_m);
  if (row.has_mapping && f.has_mapping) s += ratio(row.depth_l1_rel_vs_float, f.depth_l1_rel);
  return s;
}

namespace {
const EndTaskFigures* float_row(const std::vector<EndTaskFigures>& rows) {
  for (const EndTaskFigures& r : rows) {
    if (r.model == "float32") return &r;
  }
  return nullptr;
}
}  // namespace

int32_t best_end_task_row(const std::vector<EndTaskFigures>& rows) {
  const EndTaskFigures* f = float_row(rows);
  if (f == nullptr) return -1;
  int32_t best = -1;
  double best_score = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].model == "float32") continue;
    const double sc = end_task_score(rows[i], *f);
    if (best < 0 || sc < best_score)
      best = static_cast<int32_t>(i), best_score = sc;  // ties: first
  }
  return best;
}

std::string end_task_text(const std::vector<EndTaskFigures>& rows) {
  const EndTaskFigures* f = float_row(rows);
  const int32_t best = best_end_task_row(rows);
  std::string s =
      "end task: tracking-only RPE (1 frame, GT-depth keyframes), mapping-only depth "
      "(GT poses)\n";
  char line[400];
  std::snprintf(line, sizeof line, "%-11s %7s %11s %11s %13s %13s %9s %11s %8s\n", "model",
                "frames", "RPE t (m)", "RPE r (deg)", "vs float t", "vs float r", "L1-rel",
                "L1-rel/flt", "score");
  s += line;
  for (size_t i = 0; i < rows.size(); ++i) {
    const EndTaskFigures& r = rows[i];
    std::snprintf(line, sizeof line,
                  "%-11s %7lld %11.5f %11.4f %13.6f %13.5f %9.4f %11.5f %8.4f%s\n", r.model.c_str(),
                  static_cast<long long>(r.frames), r.rpe_trans_m, r.rpe_rot_deg,
                  r.rpe_trans_vs_float_m, r.rpe_rot_vs_float_deg, r.depth_l1_rel,
                  r.depth_l1_rel_vs_float, f != nullptr ? end_task_score(r, *f) : 0.0,
                  static_cast<int32_t>(i) == best ? "  <- best" : "");
    s += line;
  }
  s += "score = RPE_t(int8 vs float) / RPE_t(float vs GT) + L1-rel(int8 vs float) / "
       "L1-rel(float vs GT); lower is better\n";
  return s;
}

std::string end_task_json(const std::vector<EndTaskFigures>& rows) {
  const EndTaskFigures* f = float_row(rows);
  const int32_t best = best_end_task_row(rows);
  io::Json js = io::Json::array();
  for (const EndTaskFigures& r : rows) {
    js.push_back({{"model", r.model},
                  {"frames", r.frames},
                  {"keyframes", r.keyframes},
                  {"has_tracking", r.has_tracking},
                  {"has_mapping", r.has_mapping},
                  {"rpe_trans_m", nine_digits(r.rpe_trans_m)},
                  {"rpe_rot_deg", nine_digits(r.rpe_rot_deg)},
                  {"rpe_trans_vs_float_m", nine_digits(r.rpe_trans_vs_float_m)},
                  {"rpe_rot_vs_float_deg", nine_digits(r.rpe_rot_vs_float_deg)},
                  {"depth_l1_rel", nine_digits(r.depth_l1_rel)},
                  {"depth_l1_rel_vs_float", nine_digits(r.depth_l1_rel_vs_float)},
                  {"score", nine_digits(f != nullptr ? end_task_score(r, *f) : 0.0)}});
  }
  return io::json_document(
      {{"rows", std::move(js)},
       {"best", best >= 0 ? rows[static_cast<size_t>(best)].model : std::string()}});
}

Status write_report(const QuantReport& r, const std::string& dir, std::string* error) {
  std::string path;
  for (size_t i = 0; i <= dir.size(); ++i) {  // mkdir -p
    if (i == dir.size() || dir[i] == '/') {
      path = dir.substr(0, i);
      if (!path.empty() && ::mkdir(path.c_str(), 0777) != 0 && errno != EEXIST) {
        return fail(error, dir + ": cannot create (" + std::strerror(errno) + ")");
      }
    }
  }
  const std::pair<const char*, std::string> files[] = {
      {"report.txt", report_text(r)}, {"report.json", report_json(r)}, {"sqnr.svg", report_svg(r)}};
  for (const auto& fcontent : files) {
    std::ofstream f(dir + "/" + fcontent.first, std::ios::binary);
    f << fcontent.second;
    if (!f) return fail(error, dir + "/" + fcontent.first + ": cannot write");
  }
  return Status::kOk;
}

}  // namespace quant
}  // namespace deeptam
