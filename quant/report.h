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
  LayerQuantInfo quant;       ///< what the quantizer chose for this layer
  double sqnr_db = 0;         ///< 10 log10(sum f^2 / sum (f - deq(q))^2); +inf-like 200 if exact
  double max_abs_error = 0;   ///< max |f - deq(q)|
  int64_t elements = 0;       ///< values compared (all samples)
  bool is_output = false;     ///< a graph output of the float model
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

}  // namespace quant
}  // namespace deeptam

#endif  // DEEPTAM_QUANT_REPORT_H_
