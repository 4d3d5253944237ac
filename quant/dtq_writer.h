// Builds .dtq model files (host side: allocates freely, never throws across its API).
#ifndef DEEPTAM_QUANT_DTQ_WRITER_H_
#define DEEPTAM_QUANT_DTQ_WRITER_H_

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "deeptam/ops.h"
#include "deeptam/status.h"
#include "deeptam/tensor.h"

namespace deeptam {
namespace quant {

/// Quantization parameters of one tensor as the writer stores them.
struct QuantSpec {
  std::vector<float> scale;         ///< empty: not quantized; 1 entry: per tensor
  std::vector<int32_t> zero_point;  ///< same length as scale
  int32_t axis = 0;
  static QuantSpec per_tensor(float s, int32_t zp) { return QuantSpec{{s}, {zp}, 0}; }
};

/// Accumulates tensors, ops and metadata, then serializes them in the layout of
/// lib/core/dtq_format.h. Tensor ids are returned in creation order, starting at 0.
class DtqWriter {
 public:
  /// An activation (graph input, intermediate or output). dims are outermost first (NHWC).
  int32_t add_activation(const std::string& name, DType dtype, std::vector<int32_t> dims,
                         QuantSpec quant = {});
  /// A constant; `bytes` must hold exactly product(dims) * dtype_size(dtype) bytes.
  int32_t add_constant(const std::string& name, DType dtype, std::vector<int32_t> dims,
                       std::vector<uint8_t> bytes, QuantSpec quant = {}, uint32_t packing = 0);
  /// Typed helpers for constants.
  int32_t add_constant_f32(const std::string& name, std::vector<int32_t> dims,
                           const std::vector<float>& values, QuantSpec quant = {});
  int32_t add_constant_s32(const std::string& name, std::vector<int32_t> dims,
                           const std::vector<int32_t>& values);
  int32_t add_constant_s8(const std::string& name, std::vector<int32_t> dims,
                          const std::vector<int8_t>& values, QuantSpec quant = {});
  /// Appends an op (ops execute in the order they are added). attrs: up to kMaxOpAttrs words.
  void add_op(OpType type, const std::string& name, std::vector<int32_t> inputs,
              std::vector<int32_t> outputs, std::vector<int32_t> attrs = {});
  void set_inputs(std::vector<int32_t> ids) { inputs_ = std::move(ids); }
  void set_outputs(std::vector<int32_t> ids) { outputs_ = std::move(ids); }
  void set_meta(const std::string& key, const std::string& value);

  /// Serializes. Fails with kInvalidArgument (message in *error) on inconsistent input, e.g.
  /// a constant whose byte count does not match its shape, or more attrs than kMaxOpAttrs.
  Status serialize(std::vector<uint8_t>* out, std::string* error = nullptr) const;
  /// serialize() then write the bytes to `path` (atomically: temp file + rename).
  Status write_file(const std::string& path, std::string* error = nullptr) const;

  int32_t num_tensors() const { return static_cast<int32_t>(tensors_.size()); }

 private:
  struct Tensor {
    std::string name;
    DType dtype;
    std::vector<int32_t> dims;
    QuantSpec quant;
    bool constant;
    std::vector<uint8_t> bytes;
    uint32_t packing;
  };
  struct Op {
    OpType type;
    std::string name;
    std::vector<int32_t> inputs, outputs, attrs;
  };
  std::vector<Tensor> tensors_;
  std::vector<Op> ops_;
  std::vector<int32_t> inputs_, outputs_;
  std::vector<std::pair<std::string, std::string>> meta_;
};

}  // namespace quant
}  // namespace deeptam

#endif  // DEEPTAM_QUANT_DTQ_WRITER_H_
