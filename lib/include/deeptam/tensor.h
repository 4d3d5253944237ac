// Element types, quantization parameters and non-owning NHWC tensor views.
#ifndef DEEPTAM_TENSOR_H_
#define DEEPTAM_TENSOR_H_

#include <cstddef>
#include <cstdint>

namespace deeptam {

/// Element type. Values are stored in .dtq files: never renumber.
enum class DType : uint8_t {
  kInvalid = 0,
  kS8 = 1,   ///< int8, asymmetric (activations) or symmetric (weights) quantized
  kS32 = 2,  ///< int32: biases, requantization tables
  kF32 = 3,  ///< float32: the accuracy reference
  kU8 = 4,   ///< uint8: raw camera images entering through per-channel input quantization
};

/// Bytes per element; 0 for kInvalid.
constexpr size_t dtype_size(DType t) {
  return t == DType::kS8 || t == DType::kU8 ? 1 : (t == DType::kS32 || t == DType::kF32 ? 4 : 0);
}
const char* dtype_name(DType t);

/// real = scale * (q - zero_point). Per-tensor when count == 1, else one entry per index of
/// `axis` (weights: axis 0 = output channel of OHWI; network inputs: axis 3 = channel of NHWC).
/// The arrays point into the model blob (read-only) or into caller memory.
struct QuantParams {
  const float* scale = nullptr;
  const int32_t* zero_point = nullptr;
  int32_t count = 0;  ///< 0: not quantized (f32/s32 tensors)
  int32_t axis = 0;
};

constexpr int kMaxRank = 4;

/// A non-owning view of an NHWC tensor (lower ranks are stored with leading dims of 1).
/// Elements of pixel (n, y, x) start at data + ((n*h + y)*w + x) * pixel_stride elements, and
/// its `c` channels are contiguous. pixel_stride > c when the view is a channel slice of a
/// zero-copy concat; otherwise pixel_stride == c.
struct TensorView {
  void* data = nullptr;
  DType dtype = DType::kInvalid;
  int32_t n = 1, h = 1, w = 1, c = 1;
  int32_t pixel_stride = 1;  ///< in elements
  QuantParams quant;

  int64_t elements() const { return int64_t{n} * h * w * c; }
  /// Bytes spanned from the first to one past the last element.
  size_t span_bytes() const {
    if (elements() == 0) return 0;
    return (static_cast<size_t>(int64_t{n} * h * w - 1) * static_cast<size_t>(pixel_stride) +
            static_cast<size_t>(c)) *
           dtype_size(dtype);
  }
  template <typename T>
  T* as() const {
    return static_cast<T*>(data);
  }
  /// Pointer to channel 0 of pixel (b, y, x).
  template <typename T>
  T* pixel(int32_t b, int32_t y, int32_t x) const {
    return static_cast<T*>(data) + ((int64_t{b} * h + y) * w + x) * pixel_stride;
  }
  /// Per-tensor scale / zero point (the first entry).
  float scale() const { return quant.count > 0 ? quant.scale[0] : 1.0f; }
  int32_t zero_point() const { return quant.count > 0 ? quant.zero_point[0] : 0; }
};

}  // namespace deeptam

#endif  // DEEPTAM_TENSOR_H_
