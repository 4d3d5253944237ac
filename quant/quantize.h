// Post-training quantization: float32 Graph + Calibration -> int8 Graph in the normative scheme
// of docs/quantization.md (docs/style.md 2.5):
//   - activations int8 asymmetric per tensor, from the calibrated ranges (widened to contain 0);
//   - weights int8 symmetric per output channel in [-127, 127], bias int32 with scale s_in*s_w,
//     requant tables [Cout, 4] computed in double (quant/multiplier.h), leaky ReLU fused through
//     the second (mult, shift) pair;
//   - concat inputs (through crop/reshape/resize views) share the concat's params, so the planner
//     makes every concat zero-copy; add rescale tables, abs_tanh LUTs and softmax exp tables;
//   - a quantize op at each graph input (per tensor, or per channel folded into the first conv),
//     a dequantize op at each graph output; layers named in keep_float stay float32 with
//     quantize/dequantize around them (mixed precision).
// Deterministic: the same float model, calibration and options give a bit-identical model.
// Host side: allocates freely, never throws.
#ifndef DEEPTAM_QUANT_QUANTIZE_H_
#define DEEPTAM_QUANT_QUANTIZE_H_

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "deeptam/ops.h"
#include "deeptam/status.h"
#include "quant/calibrate.h"

namespace deeptam {
namespace quant {

/// How float32 graph inputs enter the int8 graph.
enum class InputQuant : uint8_t {
  /// Per channel where every consumer is a conv2d (the scales fold into its weights), else per
  /// tensor.
  kAuto = 0,
  kPerTensor = 1,
};

struct QuantizeOptions {
  /// Range estimator applied to every activation (percentile and mse need a calibration that
  /// holds histograms, i.e. one calibrated with a method other than minmax).
  RangeOptions range;
  /// Op names kept in float32 (mixed precision). An unknown name is kInvalidArgument.
  std::vector<std::string> keep_float;
  InputQuant input_quant = InputQuant::kAuto;
  /// Emit softmax / soft_argmin in int8 with exp tables. Off by default: lib/core/op_validate.cc
  /// currently rejects the exp-table input of those ops (softmax: 1 input; soft_argmin: 2..3), so
  /// they stay float32 with a dequantize in front. TODO(#7): enable once the reader accepts them.
  bool int8_softmax = false;
  /// Fault injection for accuracy tests: layer (op) name -> factor. The output tensor of that
  /// layer is recorded (and consumed) with its scale multiplied by `factor`, while the layer
  /// itself still requantizes for the calibrated scale: the error a wrong stored scale causes.
  std::map<std::string, double> fault_output_scale;
};

/// What the quantizer decided for one layer (one op of the float model, its first output).
struct LayerQuantInfo {
  std::string op_name;
  OpType type = OpType::kInvalid;
  std::string float_tensor;  ///< output tensor name in the float model
  std::string int8_tensor;   ///< its counterpart in the int8 model (s8, or f32 when kept float)
  bool kept_float = false;   ///< the op runs in float32
  bool int8_output = false;  ///< int8_tensor is s8
  double observed_min = 0, observed_max = 0;  ///< calibration min / max of the float output
  double range_lo = 0, range_hi = 0;          ///< estimated clipping range (before widening)
  float scale = 0;
  int32_t zero_point = 0;
  bool has_weights = false;
  double weight_min = 0, weight_max = 0;              ///< float weights
  double weight_scale_min = 0, weight_scale_max = 0;  ///< per-channel s8 weight scales
  int32_t dead_channels = 0;                          ///< requant mult == 0
  int32_t clamped_bias = 0;  ///< channels whose weight scale grew for the bias
};

struct InputQuantInfo {
  std::string name;
  bool per_channel = false;
  std::vector<float> scale;
  std::vector<int32_t> zero_point;
};

struct QuantizedModel {
  Graph graph;
  std::vector<LayerQuantInfo> layers;
  std::vector<InputQuantInfo> inputs;
  RangeMethod method = RangeMethod::kMinMax;
  /// The LayerQuantInfo of op `name`, or nullptr.
  const LayerQuantInfo* find(const std::string& op_name) const;
};

/// Quantizes `float_model` with the ranges of `calibration` (from calibrate() on the same
/// model). kInvalidArgument (message in *error) for a model that is not float32, an unknown
/// keep_float / fault name, a missing statistic, a histogram-based method without histograms,
/// or a multiplier outside the stored range.
Status quantize_model(const Graph& float_model, const Calibration& calibration,
                      const QuantizeOptions& options, QuantizedModel* out, std::string* error);

// The offline tables (the formulas of docs/quantization.md; tests check them against an
// independent oracle in tests/support/quant_helpers.cc).

/// int8 asymmetric params covering [lo, hi] widened to contain 0: scale = (hi - lo) / 255,
/// zp = round(-128 - lo / scale) clamped to [-128, 127]. A degenerate range gets scale 2^-20.
void activation_params(double lo, double hi, float* scale, int32_t* zero_point);
/// add_s8 table [n + 1, 2]: M_i = s_i / (2 max s_j), M_n = 2 max s_j / (2^20 s_out).
Status add_rescale_table(const std::vector<double>& input_scales, double output_scale,
                         std::vector<int32_t>* table);
/// softmax_s8 / soft_argmin_s8 exp table: T[d] = floor(2^16 exp(-s_in d) + 1/2), d = 0..255.
std::vector<int32_t> softmax_exp_table(double input_scale);
/// abs_tanh_s8 LUT: lut[q + 128] = clamp(zp_out + round(|tanh(s_in (q - zp_in))| / s_out)),
/// round half away from zero.
std::vector<int8_t> abs_tanh_lut(double s_in, int32_t zp_in, double s_out, int32_t zp_out);

}  // namespace quant
}  // namespace deeptam

#endif  // DEEPTAM_QUANT_QUANTIZE_H_
