// Calibration of float32 .dtq models: an editable copy of a model graph (Graph), a host-side
// runner over the engine (GraphRunner), per-tensor activation statistics gathered over named
// calibration samples, and the range estimators (min/max, percentile, MSE-optimal).
//
// Host side (quant/): allocates freely; no exception escapes a public function. Deterministic:
// the same model and the same samples in the same order give bit-identical statistics.
#ifndef DEEPTAM_QUANT_CALIBRATE_H_
#define DEEPTAM_QUANT_CALIBRATE_H_

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "deeptam/engine.h"
#include "deeptam/model.h"
#include "deeptam/ops.h"
#include "deeptam/status.h"
#include "deeptam/tensor.h"
#include "quant/dtq_writer.h"

namespace deeptam {
namespace quant {

// ---------------------------------------------------------------------------------------------
// Graph: an owning, editable copy of a model (tensors, ops, IO, metadata).

struct GraphTensor {
  std::string name;
  DType dtype = DType::kInvalid;
  std::vector<int32_t> dims;  ///< outermost first
  bool constant = false;
  std::vector<uint8_t> bytes;  ///< constants only
  QuantSpec quant;
  uint32_t packing = 0;
  int64_t elements() const;
  /// Channels (last dim; 1 for rank 0).
  int32_t channels() const { return dims.empty() ? 1 : dims.back(); }
};

struct GraphOp {
  OpType type = OpType::kInvalid;
  std::string name;
  std::vector<int32_t> inputs, outputs;
  std::vector<int32_t> attrs;  ///< kMaxOpAttrs words (trailing zeros may be dropped)
};

struct Graph {
  std::vector<GraphTensor> tensors;
  std::vector<GraphOp> ops;
  std::vector<int32_t> inputs, outputs;
  std::vector<std::pair<std::string, std::string>> meta;

  /// Tensor id called `name`, or -1.
  int32_t find(const std::string& name) const;
  /// Index of the op called `name`, or -1.
  int32_t find_op(const std::string& name) const;
  /// Id of the op producing tensor `t`, or -1 (graph input or constant).
  int32_t producer(int32_t t) const;
  int32_t add_tensor(GraphTensor t);
  /// Metadata value of `key` or "" when absent; set_meta replaces or appends.
  std::string meta_value(const std::string& key) const;
  void set_meta(const std::string& key, const std::string& value);
};

/// The quantizer keeps graph inputs float32 behind a quantize op (docs/quantization.md "Graph
/// edges"). For the mapper's fixed-point cost-volume path the s8 tensor after that op becomes the
/// graph input `name` itself (the float tensor is renamed NAME/float_unused). False when `name`
/// is no graph input or no quantize op reads it.
bool make_graph_input_s8(Graph* g, const std::string& name);

/// Copies a parsed model into *out (replacing it). Never fails on a model that parsed.
Status graph_from_model(const ModelView& model, Graph* out, std::string* error);
/// Parses `blob` (any alignment: it is copied) and copies it into *out. kModelCorrupt etc. with
/// the reader's message in *error.
Status graph_from_bytes(const std::vector<uint8_t>& blob, Graph* out, std::string* error);
/// Reads a .dtq file into *out (kInvalidArgument when it cannot be read).
Status graph_from_file(const std::string& path, Graph* out, std::string* error);
/// Rebuilds a DtqWriter (tensor ids preserved) / the serialized bytes.
Status graph_to_writer(const Graph& g, DtqWriter* out, std::string* error);
Status graph_serialize(const Graph& g, std::vector<uint8_t>* out, std::string* error);

/// A copy of `g` whose outputs are the original outputs followed by every other tensor an op
/// produces, in op order (each once). Used to observe every activation with the engine.
Graph with_all_activations_as_outputs(const Graph& g);

// ---------------------------------------------------------------------------------------------
// GraphRunner: serializes a Graph, parses it and runs it through the engine with
// default_kernels() in an arena of exactly required_arena_bytes().

class GraphRunner {
 public:
  GraphRunner();
  ~GraphRunner();
  GraphRunner(const GraphRunner&) = delete;
  GraphRunner& operator=(const GraphRunner&) = delete;

  /// kInvalidArgument / kModelCorrupt / kUnsupported with a message in *error.
  Status load(const Graph& g, std::string* error, const EngineOptions& options = {});
  /// Runs once. `inputs[i]` holds exactly input_bytes(i) bytes for graph input i. Outputs are
  /// returned as float32: s8/u8 outputs dequantized with their tensor's params, s32 converted.
  Status run(const std::vector<const void*>& inputs, std::vector<std::vector<float>>* outputs,
             std::string* error);
  const ModelView& model() const;
  Engine& engine();
  size_t input_bytes(int32_t i) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---------------------------------------------------------------------------------------------
// Calibration samples (docs/style.md 3 item 8: keyed by input name, every input used).

/// One calibration sample: one float32 buffer per graph input, keyed by the input's NAME.
/// Every graph input must be present with exactly its element count (NHWC order); a name that
/// is not a graph input is an error (nothing is silently ignored).
struct CalibSample {
  std::map<std::string, std::vector<float>> inputs;
};

/// Checks `s` against the model's inputs (names, element counts, finiteness). kInvalidArgument
/// with a message naming the input otherwise.
Status check_sample(const Graph& g, const CalibSample& s, std::string* error);

enum class RangeMethod : uint8_t { kMinMax = 0, kPercentile = 1, kMse = 2 };
const char* range_method_name(RangeMethod m);
/// "minmax" | "percentile" | "mse"; false for another name.
bool parse_range_method(const std::string& s, RangeMethod* out);

struct RangeOptions {
  RangeMethod method = RangeMethod::kMinMax;
  double percentile = 99.99;  ///< kPercentile: keep this percentage of values inside each tail
  int32_t bins = 2048;        ///< histogram bins per tensor over [min, max] (not kMinMax)
};

/// Statistics of one activation tensor (float model) over all calibration samples.
struct TensorStats {
  std::string name;
  double min = 0.0, max = 0.0;
  double sum = 0.0, sum_sq = 0.0;
  int64_t count = 0;
  /// Histogram of `bins` equal bins over [min, max] (empty for kMinMax calibration).
  std::vector<int64_t> hist;
  /// Graph inputs only: per-channel (last axis) min and max.
  std::vector<double> channel_min, channel_max;
};

/// Progress callback: stage name, items done, items total.
using ProgressFn = std::function<void(const char* stage, int done, int total)>;

struct Calibration {
  RangeOptions options;
  int32_t num_samples = 0;
  std::map<std::string, TensorStats> tensors;  ///< keyed by tensor name (float model)
  /// The stats of `name`, or nullptr.
  const TensorStats* find(const std::string& name) const;
};

/// Runs the float model over every sample (min/max pass, and for histogram-based methods a
/// second histogram pass) and records the statistics of every graph input and every activation.
/// kInvalidArgument for an empty sample list, a non-float model, or a bad sample.
Status calibrate(const Graph& float_model, const std::vector<CalibSample>& samples,
                 const RangeOptions& options, Calibration* out, std::string* error,
                 const ProgressFn& progress = nullptr);

/// Estimated clipping range [*lo, *hi] of one tensor with `options` (min/max, percentile of the
/// histogram, or the MSE-optimal range of a grid search on the histogram). The range is not yet
/// widened to contain 0; the quantizer does that.
void estimate_range(const TensorStats& s, const RangeOptions& options, double* lo, double* hi);

/// Expected squared int8 quantization error of the histogram with the range [lo, hi]
/// (uniform rounding noise step^2/12 inside, squared clipping distance outside), per value.
double histogram_quant_mse(const TensorStats& s, double lo, double hi);

}  // namespace quant
}  // namespace deeptam

#endif  // DEEPTAM_QUANT_CALIBRATE_H_
