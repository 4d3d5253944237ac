// Graph builders of the four DeepTAM networks (docs/design.md §5 tracking levels, §7.3 fixed
// band, §7.4 narrow band, §7.5 refinement) as float32 .dtq models, through DtqWriter.
// Host side (quant/): allocates freely; no exception escapes.
//
// Layers, kernel sizes, strides, TF SAME/VALID pads, concat orders, activations and TF variable
// names follow docs/design.md exactly; widths follow train/deeptam_nets.py. docs/graphs.md
// describes the graph inputs/outputs and the weight layout conversions.
#ifndef DEEPTAM_QUANT_DEEPTAM_GRAPHS_H_
#define DEEPTAM_QUANT_DEEPTAM_GRAPHS_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "deeptam/engine.h"
#include "deeptam/status.h"
#include "quant/dtq_writer.h"

namespace deeptam {
namespace quant {

/// Which network and at which size. Defaults are the original networks.
struct NetConfig {
  /// tracking1 | tracking2 | tracking3 | mapping_fb | mapping_nb | mapping_refine
  std::string arch;
  /// Width multiplier of every hidden channel count: scaled_channels(c, width).
  double width = 1.0;
  /// Depth labels L (cost-volume channels) of the mapping networks; ignored for tracking.
  int labels = 32;
  /// Input resolution in pixels; 0 = the network's default (tracking 80x60 / 160x120 / 320x240,
  /// mapping 320x240). Mapping needs both divisible by 16.
  int width_px = 0, height_px = 0;
  /// Also emit the heads that inference never needs (tracking predict_flow0, NB cv_encoder/conv0),
  /// as extra graph outputs, so the graph holds every checkpoint parameter.
  bool include_unused = false;
  /// Tracking only: also output predict_flow3 (raw, before the 0.01 scale) [1, H/8, W/8, 4].
  bool tracking_flow3_output = false;
  /// Narrow band only: add the soft-argmin (graph input d_prev [1,H,W,1], output D_nb1).
  bool nb_soft_argmin = true;
};

/// Supplies the float32 values of one checkpoint variable in TensorFlow layout:
/// conv kernel [kh,kw,Cin,Cout], transposed conv [4,4,Cout,Cin], dense [Nin,Nout] (rows in the
/// channel-major flatten order), bias [Cout]. Must fill exactly product(tf_shape) values, or
/// return an error status with a message in *error (e.g. a missing variable).
using WeightSource =
    std::function<Status(const std::string& tf_name, const std::vector<int64_t>& tf_shape,
                         std::vector<float>* values, std::string* error)>;

/// Seeded random weights: kernels He-normal (std sqrt(2 / fan_in); fan_in = kh*kw*Cin for
/// convs, 4*Cin for the k4 s2 transposed convs (taps per output), Nin for dense), biases uniform
/// in [-0.05, 0.05]. Each variable's values depend only on (seed, name), not on build order.
WeightSource random_weights(uint32_t seed = 1);

/// All-zero weights (fast; for counting and planning).
WeightSource zero_weights();

/// Hidden channel count at a width multiplier, the rule of train/deeptam_nets.py:
/// max(1, floor(c * width + 0.5)) (round half up).
int scaled_channels(int c, double width);

/// Builds the float32 graph of `config` into `*out` (which should be empty), asking `weights`
/// for every layer's kernel and bias. kInvalidArgument (message in *error) for an unknown arch,
/// a bad width/labels/resolution, or a weight source failure (the message names the variable).
///
/// Graph inputs and outputs (NHWC, batch 1):
///   tracking<l>: inputs flow_input [1,H,W,14], depth_input [1,H,W,2] (= flow_input channels
///     9-10); outputs motion_predict [1,64,1,6] (hypothesis j in row j, raw: before the 0.1
///     scale), then predict_flow3 [1,H/8,W/8,4] if tracking_flow3_output, then predict_flow0
///     [1,H,W,4] if include_unused.
///   mapping_fb: input fb_input [1,H,W,3+L] (RGB, C_0..C_{L-1}); outputs r [1,H,W,1] and
///     s = |tanh r| [1,H,W,1] (D_fb = 0.01 + 2.49 s is left to the pipeline).
///   mapping_nb: inputs nb_input [1,H,W,3+L], d_prev [1,H,W,1] (if nb_soft_argmin), then
///     cost_volume [1,H,W,L] (only if include_unused: the dead cv_encoder/conv0 reads it);
///     outputs the learned cost L [1,H,W,L], D_nb1 [1,H,W,1] = d_prev * sum_l softmax(-L)_l
///     lambda_l with lambda = linspace(0.8, 1.2, L) (if nb_soft_argmin), then cv_encoder/conv0x
///     (if include_unused).
///   mapping_refine: input refine_input [1,H,W,4+L] (RGB, D_nb1, C_0..C_{L-1}); output the
///     inverse depth D_nb2 [1,H,W,1].
/// Metadata: role, arch, width, labels, resolution ("WxH"), include_unused, checkpoint_params
/// (every checkpoint parameter of this configuration, unused heads included, whether emitted or
/// not), unused_params, unused_macs, and for tracking level and values_per_hypothesis.
Status build_network(const NetConfig& config, const WeightSource& weights, DtqWriter* out,
                     std::string* error);

/// A serialized model in a 64-byte aligned buffer (ModelView::parse needs the alignment).
class ModelBlob {
 public:
  /// Serializes `writer` (kInvalidArgument with a message on failure).
  Status assign(const DtqWriter& writer, std::string* error);
  const uint8_t* data() const { return data_; }
  size_t size() const { return size_; }

 private:
  std::vector<uint8_t> storage_;
  const uint8_t* data_ = nullptr;
  size_t size_ = 0;
};

/// Figures of one network configuration, measured on the graphs themselves (ModelView +
/// model_stats + required_arena_bytes with default_kernels() on the host's paths).
struct NetworkFigures {
  int64_t params = 0;         ///< every checkpoint parameter (graph built with include_unused)
  int64_t macs = 0;           ///< MACs needed at inference (the default graph, unused heads pruned)
  int64_t macs_all = 0;       ///< MACs with the unused heads (graph built with include_unused)
  int64_t params_needed = 0;  ///< parameters of the default graph
  int32_t num_ops = 0;        ///< ops of the default graph
  ArenaRequirements arena;    ///< of the default graph
};

/// Builds `config` twice (include_unused false and true, zero weights), parses and plans them.
/// config.include_unused is ignored. Also checks that the default graph's checkpoint_params /
/// unused_macs metadata agree with the full graph (kInternal otherwise).
Status measure_network(const NetConfig& config, NetworkFigures* out, std::string* error);

/// Weight layout conversions used by build_network (exposed for tests).
namespace graph_layout {
/// TF conv [kh,kw,Cin,Cout] -> OHWI [Cout,kh,kw,Cin].
std::vector<float> conv_tf_to_ohwi(const std::vector<float>& tf, int kh, int kw, int cin, int cout);
/// TF transposed conv [kh,kw,Cout,Cin] -> OHWI [Cout,kh,kw,Cin] (no kernel flip: the core's
/// scatter form y[o, s*i + u - p, ...] += W[o,u,v,c] x[c,i,...] is TF's with p = 1).
std::vector<float> tconv_tf_to_ohwi(const std::vector<float>& tf, int kh, int kw, int cin,
                                    int cout);
/// TF dense [Nin,Nout] -> core [Nout,1,1,Nin] for FlattenOrder::kChannelMajor (the input index
/// k keeps its meaning c*H*W + h*W + w). With hypotheses > 0 the output neurons are permuted:
/// new neuron j*V + c = old neuron c*hypotheses + j (V = Nout / hypotheses), so a plain reshape
/// of the output to [1, hypotheses, 1, V] gives hypothesis j in row j. Applies to the bias too.
std::vector<float> dense_tf_to_fc(const std::vector<float>& tf, int nin, int nout, int hypotheses);
std::vector<float> permute_hypothesis_bias(const std::vector<float>& bias, int hypotheses);
}  // namespace graph_layout

}  // namespace quant
}  // namespace deeptam

#endif  // DEEPTAM_QUANT_DEEPTAM_GRAPHS_H_
