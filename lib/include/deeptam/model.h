// ModelView: a validated, zero-copy view of a .dtq model blob (mmapped file, flash, or memory).
#ifndef DEEPTAM_MODEL_H_
#define DEEPTAM_MODEL_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/error.h"
#include "deeptam/ops.h"
#include "deeptam/status.h"
#include "deeptam/tensor.h"

namespace deeptam {

namespace internal {
class ModelParser;  // lib/core/model.cc: fills a ModelView while validating it
}  // namespace internal

/// One tensor of the model. Pointers refer into the blob (valid while the blob lives).
struct TensorInfo {
  const char* name = "";  ///< NUL-terminated
  DType dtype = DType::kInvalid;
  int32_t rank = 0;
  int32_t dims[kMaxRank] = {1, 1, 1, 1};  ///< outermost first; dims beyond rank are 1
  QuantParams quant;
  bool is_constant = false;
  const void* data = nullptr;  ///< constants only: 64-byte aligned, read-only
  size_t data_bytes = 0;
  uint32_t packing = 0;

  int64_t elements() const {
    int64_t e = 1;
    for (int i = 0; i < rank; ++i) e *= dims[i];
    return e;
  }
  /// NHWC view of a rank <= 4 tensor (leading dims 1), without data.
  TensorView view() const;
};

/// One op of the model, in execution order.
struct OpInfo {
  OpType type = OpType::kInvalid;
  const char* name = "";
  int32_t num_inputs = 0;
  int32_t inputs[kMaxOpInputs] = {};
  int32_t num_outputs = 0;
  int32_t outputs[kMaxOpOutputs] = {};
  int32_t attrs[kMaxOpAttrs] = {};
};

/// A parsed .dtq model. Trivially copyable, owns nothing; the blob must outlive it and stay
/// unchanged. All accessors are valid only after parse() returned kOk; indices are checked by
/// the caller (DCHECK only).
class ModelView {
 public:
  /// Validates every field of `blob` (header, CRCs, section bounds, tensor records, quantization
  /// params, op records and their attributes and shapes, topological order). On failure returns
  /// kModelCorrupt or kModelVersion (kMisaligned when `blob` is not 64-byte aligned) and, when
  /// `err` is given, a message naming the offending field. Never reads outside [blob, blob+size).
  static Status parse(const void* blob, size_t size, ModelView* out, ErrorInfo* err = nullptr);

  uint16_t version_major() const { return version_major_; }
  uint16_t version_minor() const { return version_minor_; }

  int32_t num_tensors() const { return num_tensors_; }
  TensorInfo tensor(int32_t index) const;
  /// Index of the tensor called `name`, or -1.
  int32_t find_tensor(const char* name) const;

  int32_t num_ops() const { return num_ops_; }
  OpInfo op(int32_t index) const;

  int32_t num_inputs() const { return num_inputs_; }
  int32_t input(int32_t i) const;  ///< tensor id of graph input i
  int32_t num_outputs() const { return num_outputs_; }
  int32_t output(int32_t i) const;  ///< tensor id of graph output i

  int32_t num_meta() const { return num_meta_; }
  /// i-th metadata pair (NUL-terminated key and value).
  void meta_at(int32_t i, const char** key, const char** value) const;
  /// Value of metadata `key`, or nullptr when absent.
  const char* meta(const char* key) const;

  const uint8_t* blob() const { return blob_; }
  size_t blob_bytes() const { return blob_bytes_; }

 private:
  friend class internal::ModelParser;

  const uint8_t* blob_ = nullptr;
  size_t blob_bytes_ = 0;
  uint16_t version_major_ = 0, version_minor_ = 0;
  const uint8_t* strings_ = nullptr;
  size_t strings_bytes_ = 0;
  const uint8_t* tensors_ = nullptr;
  int32_t num_tensors_ = 0;
  const uint8_t* ops_ = nullptr;
  int32_t num_ops_ = 0;
  const uint8_t* quant_ = nullptr;
  size_t quant_bytes_ = 0;
  const uint8_t* io_ = nullptr;
  int32_t num_inputs_ = 0, num_outputs_ = 0;
  const uint8_t* meta_ = nullptr;
  size_t meta_bytes_ = 0;
  int32_t num_meta_ = 0;
};

}  // namespace deeptam

#endif  // DEEPTAM_MODEL_H_
