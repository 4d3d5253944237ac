// Data-movement ops (concat, crop, resize_nearest, reshape): shape checks and pixel copies shared
// by the s8 and f32 reference kernels and their ports. They never change values, so the s8
// versions require identical quantization on input and output. Static inline only.
#ifndef DEEPTAM_LIB_KERNELS_PARAMS_LAYOUT_H_
#define DEEPTAM_LIB_KERNELS_PARAMS_LAYOUT_H_

#include <cstdint>
#include <cstring>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"

namespace deeptam {

constexpr int32_t kConcatMinInputs = 2;
constexpr int32_t kConcatMaxInputs = 8;

/// Element types moved by the kernels of a domain: f32, or the 1-byte types s8 and u8.
static inline bool mover_dtype_ok(DType t, bool f32) {
  return f32 ? t == DType::kF32 : (t == DType::kS8 || t == DType::kU8);
}

/// attrs[kAxis] of concat and softmax: the NHWC channel axis, written 3 or -1.
static inline bool channel_axis_ok(const int32_t* attrs) {
  return attrs != nullptr && (attrs[attr::kAxis] == 3 || attrs[attr::kAxis] == -1);
}

/// Copies `count` channels of one pixel. Identical source and destination (a zero-copy alias)
/// is a no-op; other overlaps are the planner's bug and are not handled.
static inline void copy_channels(const TensorView& src, int32_t sb, int32_t sy, int32_t sx,
                                 int32_t sc, const TensorView& dst, int32_t db, int32_t dy,
                                 int32_t dx, int32_t dc, int32_t count) {
  const uint8_t* s = view_bytes(src, sb, sy, sx, sc);
  uint8_t* d = view_bytes(dst, db, dy, dx, dc);
  if (s != d) std::memcpy(d, s, static_cast<size_t>(count) * dtype_size(dst.dtype));
}

/// concat over channels: 2..8 inputs with the output's N, H, W; channel counts add up to its C.
static inline bool concat_ok(const KernelCall& call, bool f32) {
  if (call.inputs == nullptr || call.outputs == nullptr || call.num_outputs != 1) return false;
  if (call.num_inputs < kConcatMinInputs || call.num_inputs > kConcatMaxInputs) return false;
  if (!channel_axis_ok(call.attrs)) return false;
  const TensorView& y = call.outputs[0];
  if (!view_shape_ok(y) || !mover_dtype_ok(y.dtype, f32)) return false;
  int64_t channels = 0;
  for (int32_t i = 0; i < call.num_inputs; ++i) {
    const TensorView& x = call.inputs[i];
    if (!view_shape_ok(x) || x.dtype != y.dtype || x.n != y.n || x.h != y.h || x.w != y.w) {
      return false;
    }
    if (!f32 && !same_quant(x.quant, y.quant)) return false;
    channels += x.c;
  }
  return channels == y.c;
}

/// Copies every input into its channel slice of the output (skipping aliased slices).
static inline void concat_run(const KernelCall& call) {
  const TensorView& y = call.outputs[0];
  for (int32_t b = 0; b < y.n; ++b) {
    for (int32_t iy = 0; iy < y.h; ++iy) {
      for (int32_t ix = 0; ix < y.w; ++ix) {
        int32_t offset = 0;
        for (int32_t i = 0; i < call.num_inputs; ++i) {
          const TensorView& x = call.inputs[i];
          copy_channels(x, b, iy, ix, 0, y, b, iy, ix, offset, x.c);
          offset += x.c;
        }
      }
    }
  }
}

/// crop: output N and C equal the input's; the window at (kOffsetY, kOffsetX) fits.
static inline bool crop_ok(const KernelCall& call, bool f32) {
  if (call.inputs == nullptr || call.outputs == nullptr || call.attrs == nullptr) return false;
  if (call.num_inputs != 1 || call.num_outputs != 1) return false;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const int32_t oy = call.attrs[attr::kOffsetY], ox = call.attrs[attr::kOffsetX];
  if (!view_shape_ok(x) || !view_shape_ok(y) || !mover_dtype_ok(x.dtype, f32) ||
      x.dtype != y.dtype) {
    return false;
  }
  if (!f32 && !same_quant(x.quant, y.quant)) return false;
  return y.n == x.n && y.c == x.c && oy >= 0 && ox >= 0 && int64_t{oy} + y.h <= x.h &&
         int64_t{ox} + y.w <= x.w;
}

static inline void crop_run(const KernelCall& call) {
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const int32_t oy = call.attrs[attr::kOffsetY], ox = call.attrs[attr::kOffsetX];
  for (int32_t b = 0; b < y.n; ++b) {
    for (int32_t iy = 0; iy < y.h; ++iy) {
      for (int32_t ix = 0; ix < y.w; ++ix)
        copy_channels(x, b, iy + oy, ix + ox, 0, y, b, iy, ix, 0, y.c);
    }
  }
}

/// resize_nearest by integer decimation: out[y, x] = in[fy*y, fx*x], factors >= 1, in range.
static inline bool resize_nearest_ok(const KernelCall& call, bool f32) {
  if (call.inputs == nullptr || call.outputs == nullptr || call.attrs == nullptr) return false;
  if (call.num_inputs != 1 || call.num_outputs != 1) return false;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const int32_t fy = call.attrs[attr::kFactorY], fx = call.attrs[attr::kFactorX];
  if (!view_shape_ok(x) || !view_shape_ok(y) || !mover_dtype_ok(x.dtype, f32) ||
      x.dtype != y.dtype) {
    return false;
  }
  if (!f32 && !same_quant(x.quant, y.quant)) return false;
  return y.n == x.n && y.c == x.c && fy >= 1 && fx >= 1 && int64_t{fy} * (y.h - 1) < x.h &&
         int64_t{fx} * (y.w - 1) < x.w;
}

static inline void resize_nearest_run(const KernelCall& call) {
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const int32_t fy = call.attrs[attr::kFactorY], fx = call.attrs[attr::kFactorX];
  for (int32_t b = 0; b < y.n; ++b) {
    for (int32_t iy = 0; iy < y.h; ++iy) {
      for (int32_t ix = 0; ix < y.w; ++ix)
        copy_channels(x, b, fy * iy, fx * ix, 0, y, b, iy, ix, 0, y.c);
    }
  }
}

/// reshape: same dtype (domain types plus s32 in the s8 domain), same element count.
static inline bool reshape_ok(const KernelCall& call, bool f32) {
  if (call.inputs == nullptr || call.outputs == nullptr) return false;
  if (call.num_inputs != 1 || call.num_outputs != 1) return false;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  if (!view_shape_ok(x) || !view_shape_ok(y) || x.dtype != y.dtype) return false;
  if (!mover_dtype_ok(x.dtype, f32) && !(!f32 && x.dtype == DType::kS32)) return false;
  if (!f32 && !same_quant(x.quant, y.quant)) return false;
  return x.elements() == y.elements();
}

/// Copies element k of the input (logical NHWC order) to element k of the output. An aliased
/// dense pair is left as is (the planner's view); an aliased strided pair is refused.
static inline bool reshape_run(const KernelCall& call) {
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  if (x.data == y.data) return x.pixel_stride == x.c && y.pixel_stride == y.c;
  const int64_t count = x.elements();
  const size_t es = dtype_size(x.dtype);
  for (int64_t k = 0; k < count; ++k) {
    const int64_t xp = k / x.c, yp = k / y.c;
    const uint8_t* s = static_cast<const uint8_t*>(x.data) +
                       (xp * x.pixel_stride + k % x.c) * static_cast<int64_t>(es);
    uint8_t* d =
        static_cast<uint8_t*>(y.data) + (yp * y.pixel_stride + k % y.c) * static_cast<int64_t>(es);
    std::memcpy(d, s, es);
  }
  return true;
}

}  // namespace deeptam

#endif  // DEEPTAM_LIB_KERNELS_PARAMS_LAYOUT_H_
