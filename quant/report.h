// Accuracy report of a quantized model: per-layer SQNR (dB) of the int8 activations
// (dequantized) against the float32 activations on a set of samples (the calibration set),
// with the weight and activation ranges the quantizer chose. Text, JSON and an SVG bar chart.
// Host side: allocates freely, never throws.
#ifndef DEEPTAM_QUANT_REPORT_H_
#define DEEPTAM_QUANT_REPORT_H_

#include <cstdint>
#include <string>
#include <vector>

#include "deeptam/status.h"
#include "quant/calibrate.h"
#include "quant/quantize.h"

namespace deeptam {
namespace quant {

struct LayerReport {
  LayerQuantInfo quant;      ///< what the quantizer chose for this layer
  double sqnr_db = 0;        ///< 10 log10(sum f^2 / sum (f - deq(q))^2); +inf-like 200 if exact
  double max_abs_error = 0;  ///< max |f - deq(q)|
  int64_t elements = 0;      ///< values compared (all samples)
  bool is_output = false;    ///< a graph output of the float model
};

struct QuantReport {
  std::string method;
  int32_t num_samples = 0;
  std::vector<LayerReport> layers;  ///< in op order of the float model
  /// The report of the layer whose op is called `name`, or nullptr.
  const LayerReport* find(const std::string& op_name) const;
  /// Lowest SQNR over the graph outputs.
  double min_output_sqnr_db() const;
};

/// Runs `float_model` and `quantized.graph` (both with every activation as an output) on each
/// sample and compares every layer. kInvalidArgument on a bad sample or a model that fails to
/// run (message in *error).
Status evaluate_quantization(const Graph& float_model, const QuantizedModel& quantized,
                             const std::vector<CalibSample>& samples, QuantReport* out,
                             std::string* error, const ProgressFn& progress = nullptr);

/// Human-readable table, one line per layer.
std::string report_text(const QuantReport& r);
/// JSON object {"method", "num_samples", "layers": [{...}]}.
std::string report_json(const QuantReport& r);
/// SVG bar chart of per-layer SQNR (kept-float layers drawn grey).
std::string report_svg(const QuantReport& r);
/// Writes report.txt, report.json and sqnr.svg into `dir` (created if missing).
Status write_report(const QuantReport& r, const std::string& dir, std::string* error);

// ---------------------------------------------------------------------------------------------
// End-task figures (issue 7): what quantization does to the pipeline's outputs. Computed by the
// caller (cli/quant_pipeline.h: tracking-only RPE with ground-truth-depth keyframes, mapping-
// only depth with ground-truth poses); formatted and ranked here.

struct EndTaskFigures {
  std::string model;  ///< "float32" or the estimator ("minmax", "percentile", "mse")
  bool has_tracking = false, has_mapping = false;
  int64_t frames = 0, keyframes = 0;
  /// RPE (1-frame delta) RMSE against the ground truth, and against the float32 trajectory.
  double rpe_trans_m = 0, rpe_rot_deg = 0;
  double rpe_trans_vs_float_m = 0, rpe_rot_vs_float_deg = 0;
  /// Mean over keyframes of the depth L1-rel against the ground truth, and against float32.
  double depth_l1_rel = 0, depth_l1_rel_vs_float = 0;
};

/// Quantization cost of one int8 row relative to the float32 row (the model's own error):
/// rpe_trans_vs_float / rpe_trans(float) + depth_l1_rel_vs_float / depth_l1_rel(float), over
/// the parts both rows have. Lower is better; 0 for the float row itself.
double end_task_score(const EndTaskFigures& row, const EndTaskFigures& float_row);
/// Index of the int8 row (model != "float32") with the lowest score, or -1.
int32_t best_end_task_row(const std::vector<EndTaskFigures>& rows);
/// Table (one line per row, the best estimator marked) / JSON {"rows": [...], "best": name}.
std::string end_task_text(const std::vector<EndTaskFigures>& rows);
std::string end_task_json(const std::vector<EndTaskFigures>& rows);

}  // namespace quant
}  // namespace deeptam

#endif  // DEEPTAM_QUANT_REPORT_H_
