// Shared checks and accessors of the reference kernels and their ports: tensor-view validity,
// zero-point lookup, activation clamps and float attributes. Types and static inline functions
// only (port TUs include this header, docs/style.md 2.1).
#ifndef DEEPTAM_LIB_KERNELS_PARAMS_COMMON_H_
#define DEEPTAM_LIB_KERNELS_PARAMS_COMMON_H_

#include <cstdint>
#include <cstring>

#include "deeptam/kernel_abi.h"
#include "deeptam/ops.h"
#include "deeptam/tensor.h"

namespace deeptam {

/// Positive dims and pixel_stride >= c.
static inline bool view_shape_ok(const TensorView& t) {
  return t.n >= 1 && t.h >= 1 && t.w >= 1 && t.c >= 1 && t.pixel_stride >= t.c;
}

/// Positive dims and densely packed (pixel_stride == c): constants, tables, weights.
static inline bool view_dense(const TensorView& t) {
  return view_shape_ok(t) && t.pixel_stride == t.c;
}

/// Activation quantization accepted by the s8 kernels: per tensor (count 1), with a zero point in
/// [-128, 127] for s8 and [0, 255] for u8.
static inline bool quant_per_tensor_ok(const TensorView& t) {
  if (t.quant.count != 1 || t.quant.zero_point == nullptr) return false;
  const int32_t zp = t.quant.zero_point[0];
  return t.dtype == DType::kU8 ? (zp >= 0 && zp <= 255) : (zp >= -128 && zp <= 127);
}

/// Per tensor, or per channel (count == c, axis 3) as network inputs carry it. Zero points are
/// only range-checked at run time when the data is there (quant arrays may come from the model).
static inline bool quant_per_tensor_or_channel_ok(const TensorView& t) {
  if (t.quant.count == 1) return quant_per_tensor_ok(t);
  return t.quant.count == t.c && t.quant.axis == 3 && t.quant.zero_point != nullptr;
}

/// Zero point of channel c (per tensor or per channel).
static inline int32_t quant_zero_point(const QuantParams& q, int32_t c) {
  return q.count > 1 ? q.zero_point[c] : q.zero_point[0];
}

/// Scale of channel c (per tensor or per channel).
static inline float quant_scale(const QuantParams& q, int32_t c) {
  return q.count > 1 ? q.scale[c] : q.scale[0];
}

/// Identical quantization (same count, axis, scales and zero points); both unquantized also
/// counts as identical. Data movers (concat, crop, resize, reshape) require it.
static inline bool same_quant(const QuantParams& a, const QuantParams& b) {
  if (a.count != b.count) return false;
  if (a.count == 0) return true;
  if (a.count > 1 && a.axis != b.axis) return false;
  if (a.scale == nullptr || b.scale == nullptr || a.zero_point == nullptr ||
      b.zero_point == nullptr) {
    return false;
  }
  for (int32_t i = 0; i < a.count; ++i) {
    if (a.scale[i] != b.scale[i] || a.zero_point[i] != b.zero_point[i]) return false;
  }
  return true;
}

/// Same N, H, W, C.
static inline bool same_shape(const TensorView& a, const TensorView& b) {
  return a.n == b.n && a.h == b.h && a.w == b.w && a.c == b.c;
}

/// True for the activation codes of deeptam/ops.h.
static inline bool activation_ok(int32_t code) {
  return code == static_cast<int32_t>(Activation::kNone) ||
         code == static_cast<int32_t>(Activation::kLeakyRelu) ||
         code == static_cast<int32_t>(Activation::kRelu);
}

/// Lower clamp of an s8 output: zp_out for ReLU (real 0), else -128.
static inline int32_t activation_qmin(Activation act, int32_t zp_out) {
  return act == Activation::kRelu ? (zp_out > -128 ? zp_out : -128) : -128;
}

/// The float stored bit for bit in an attribute word (kAlphaBits).
static inline float attr_float(const int32_t* attrs, int index) {
  float f = 0.0f;
  std::memcpy(&f, &attrs[index], sizeof f);
  return f;
}

/// Float activation of the f32 kernels: lrelu(x) = alpha*x for x < 0 (alpha in kAlphaBits).
static inline float apply_activation_f32(float x, Activation act, float alpha) {
  if (act == Activation::kRelu) return x < 0.0f ? 0.0f : x;
  if (act == Activation::kLeakyRelu) return x < 0.0f ? alpha * x : x;
  return x;
}

/// Wrap-around int32 value of an exact sum (what int32 SIMD lanes hold). The quantizer
/// guarantees that the exact accumulator fits in int32, so this never changes a valid result.
static inline int32_t wrap_s32(int64_t v) {
  return static_cast<int32_t>(static_cast<uint32_t>(static_cast<uint64_t>(v)));
}

/// Byte pointer to channel `ch` of pixel (b, y, x), for any element size.
static inline uint8_t* view_bytes(const TensorView& t, int32_t b, int32_t y, int32_t x,
                                  int32_t ch) {
  const int64_t elem = (((int64_t{b} * t.h + y) * t.w + x) * t.pixel_stride + ch);
  return static_cast<uint8_t*>(t.data) + elem * static_cast<int64_t>(dtype_size(t.dtype));
}

/// Tiles of the kernels that split by output row (conv2d, tconv2d): one unit per row of every
/// batch image, unit b * out_h + oy.
static inline int32_t output_row_tiles(const KernelCall& call) {
  if (call.outputs == nullptr || call.num_outputs < 1) return 1;
  const int64_t rows = int64_t{call.outputs[0].n} * call.outputs[0].h;
  return rows < 1 ? 1 : (rows > INT32_MAX ? INT32_MAX : static_cast<int32_t>(rows));
}

/// The rows [*y0, *y1) of batch image b inside the call's tile of output rows
/// (output_row_tiles). False when the tile holds no row of image b.
static inline bool tile_rows(const KernelCall& call, int32_t b, int32_t out_h, int32_t* y0,
                             int32_t* y1) {
  const int64_t first = int64_t{b} * out_h;
  const int64_t lo = call.tile_begin > first ? int64_t{call.tile_begin} : first;
  const int64_t hi =
      int64_t{call.tile_end} < first + out_h ? int64_t{call.tile_end} : first + out_h;
  if (lo >= hi) return false;
  *y0 = static_cast<int32_t>(lo - first);
  *y1 = static_cast<int32_t>(hi - first);
  return true;
}

/// Output channels per unit of the kernels that split by output channel (fc).
constexpr int32_t kChannelTile = 16;

/// Tiles of a call split by blocks of kChannelTile output channels (of every batch item).
static inline int32_t output_channel_tiles(const KernelCall& call) {
  if (call.outputs == nullptr || call.num_outputs < 1) return 1;
  const int32_t c = call.outputs[0].c;
  return c < 1 ? 1 : (c + kChannelTile - 1) / kChannelTile;
}

/// The output channels [*c0, *c1) of the call's tile (output_channel_tiles) for `channels`
/// outputs; possibly empty.
static inline void tile_channels(const KernelCall& call, int32_t channels, int32_t* c0,
                                 int32_t* c1) {
  const int64_t lo = int64_t{call.tile_begin} * kChannelTile;
  const int64_t hi = int64_t{call.tile_end} * kChannelTile;
  *c0 = static_cast<int32_t>(lo < channels ? (lo < 0 ? 0 : lo) : channels);
  *c1 = static_cast<int32_t>(hi < channels ? (hi < *c0 ? *c0 : hi) : channels);
}

}  // namespace deeptam

#endif  // DEEPTAM_LIB_KERNELS_PARAMS_COMMON_H_
