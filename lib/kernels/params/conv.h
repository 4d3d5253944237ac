// Geometry of conv2d and tconv2d calls, extracted and validated once from a KernelCall so that
// reference and port kernels agree on the contract. Static inline only (docs/style.md 2.1).
//
// Inputs (lib/ops/conv2d.cc, tconv2d.cc): 0 x [N, H, W, Cin] (f32, or s8/u8 with per-tensor or
// per-channel zero points), 1 weights OHWI [Cout, kh, kw, Cin] (dense), 2 bias [Cout] (f32 or
// s32, dense), 3 (s8 only) requant s32 [Cout, 4] = RequantChannel per output channel (dense).
#ifndef DEEPTAM_LIB_KERNELS_PARAMS_CONV_H_
#define DEEPTAM_LIB_KERNELS_PARAMS_CONV_H_

#include <cstdint>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/requant.h"

namespace deeptam {

struct ConvGeometry {
  int32_t batch = 0;
  int32_t in_h = 0, in_w = 0, in_c = 0;
  int32_t out_h = 0, out_w = 0, out_c = 0;
  int32_t kernel_h = 0, kernel_w = 0;
  int32_t stride_h = 1, stride_w = 1;
  int32_t pad_top = 0, pad_bottom = 0, pad_left = 0, pad_right = 0;
  Activation activation = Activation::kNone;
  float alpha = 0.0f;  ///< f32 leaky slope (s8 kernels use the negative requant pair instead)
};

/// conv2d output size along one axis: floor((in + pads - k) / s) + 1, or 0 when none.
static inline int32_t conv_out_size(int32_t in, int32_t k, int32_t s, int32_t pad_before,
                                    int32_t pad_after) {
  const int32_t span = in + pad_before + pad_after - k;
  return span < 0 ? 0 : span / s + 1;
}

/// Fills `g` from a conv2d (transposed == false) or tconv2d (transposed == true) call and
/// checks everything but dtypes and quantization. `s8` selects the 4-input form with the
/// requant table. False when the call is malformed.
static inline bool conv_geometry(const KernelCall& call, bool transposed, bool s8,
                                 ConvGeometry* g) {
  if (call.inputs == nullptr || call.outputs == nullptr || call.attrs == nullptr) return false;
  if (call.num_inputs != (s8 ? 4 : 3) || call.num_outputs != 1) return false;
  const TensorView& x = call.inputs[0];
  const TensorView& w = call.inputs[1];
  const TensorView& b = call.inputs[2];
  const TensorView& y = call.outputs[0];
  if (!view_shape_ok(x) || !view_dense(w) || !view_dense(b) || !view_shape_ok(y)) return false;
  const int32_t* a = call.attrs;
  g->batch = x.n;
  g->in_h = x.h;
  g->in_w = x.w;
  g->in_c = x.c;
  g->out_h = y.h;
  g->out_w = y.w;
  g->out_c = y.c;
  g->kernel_h = w.h;
  g->kernel_w = w.w;
  g->stride_h = a[attr::kStrideH];
  g->stride_w = a[attr::kStrideW];
  g->pad_top = a[attr::kPadTop];
  g->pad_bottom = a[attr::kPadBottom];
  g->pad_left = a[attr::kPadLeft];
  g->pad_right = a[attr::kPadRight];
  if (!activation_ok(a[attr::kActivation])) return false;
  g->activation = static_cast<Activation>(a[attr::kActivation]);
  g->alpha = attr_float(a, attr::kAlphaBits);
  if (g->stride_h < 1 || g->stride_w < 1) return false;
  if (g->pad_top < 0 || g->pad_bottom < 0 || g->pad_left < 0 || g->pad_right < 0) return false;
  if (w.n != g->out_c || w.c != g->in_c || y.n != x.n) return false;
  if (b.elements() != g->out_c) return false;
  if (s8 && (!view_dense(call.inputs[3]) || call.inputs[3].elements() != int64_t{4} * g->out_c)) {
    return false;
  }
  if (transposed) {
    // Scatter form: the output size is the output view's; only the top/left crop is an attr.
    return g->pad_bottom == 0 && g->pad_right == 0;
  }
  return g->out_h == conv_out_size(g->in_h, g->kernel_h, g->stride_h, g->pad_top, g->pad_bottom) &&
         g->out_w == conv_out_size(g->in_w, g->kernel_w, g->stride_w, g->pad_left, g->pad_right);
}

/// s8-domain dtype and quantization checks shared by conv2d_s8 and tconv2d_s8 (and fc_s8):
/// x s8 or u8 with per-tensor or per-channel zero points, weights s8, bias s32, table s32,
/// output s8 per tensor.
static inline bool conv_s8_types_ok(const KernelCall& call) {
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  return (x.dtype == DType::kS8 || x.dtype == DType::kU8) && quant_per_tensor_or_channel_ok(x) &&
         call.inputs[1].dtype == DType::kS8 && call.inputs[2].dtype == DType::kS32 &&
         call.inputs[3].dtype == DType::kS32 && y.dtype == DType::kS8 && quant_per_tensor_ok(y);
}

/// f32 dtype checks shared by conv2d_f32, tconv2d_f32 and fc_f32.
static inline bool conv_f32_types_ok(const KernelCall& call) {
  return call.inputs[0].dtype == DType::kF32 && call.inputs[1].dtype == DType::kF32 &&
         call.inputs[2].dtype == DType::kF32 && call.outputs[0].dtype == DType::kF32;
}

/// Row o of an s32 requant table [Cout, 4].
static inline RequantChannel requant_channel(const int32_t* table, int32_t o) {
  const int32_t* r = table + int64_t{4} * o;
  return RequantChannel{r[0], r[1], r[2], r[3]};
}

/// Input row (or column) of tconv2d output coordinate `out` and kernel tap `k`, or -1 when the
/// tap does not land there: out = s*i + k - pad  <=>  i = (out + pad - k) / s, if divisible.
static inline int32_t tconv_source_index(int32_t out, int32_t k, int32_t stride, int32_t pad,
                                         int32_t in_size) {
  const int32_t t = out + pad - k;
  if (t < 0 || t % stride != 0) return -1;
  const int32_t i = t / stride;
  return i < in_size ? i : -1;
}

/// The float input pixel that tap (u, v) of output pixel (b, oy, ox) reads, or nullptr where it
/// lies in the padding: conv2d (`transposed` false) or the gather form of tconv2d. The float
/// reference and its ports take their taps from here.
static inline const float* conv_f32_source(const ConvGeometry& g, const TensorView& x,
                                           bool transposed, int32_t b, int32_t oy, int32_t ox,
                                           int32_t u, int32_t v) {
  if (transposed) {
    const int32_t iy = tconv_source_index(oy, u, g.stride_h, g.pad_top, g.in_h);
    const int32_t ix = tconv_source_index(ox, v, g.stride_w, g.pad_left, g.in_w);
    return iy < 0 || ix < 0 ? nullptr : x.pixel<const float>(b, iy, ix);
  }
  const int32_t iy = oy * g.stride_h + u - g.pad_top;
  const int32_t ix = ox * g.stride_w + v - g.pad_left;
  if (iy < 0 || iy >= g.in_h || ix < 0 || ix >= g.in_w) return nullptr;
  return x.pixel<const float>(b, iy, ix);
}

/// Outputs [o0, o0 + N) of one pixel of the float32 reference convolution (conv2d and tconv2d):
/// out[o] = act(bias[o] + sum over the taps (u, v ascending) that have a source pixel, c
/// ascending, of w[o,u,v,c] * x[c]); `source(u, v)` is the tap's input pixel or nullptr
/// (padding). N independent sums (a fixed N keeps them in registers) instead of one serial
/// chain: several times faster, and each output's additions stay in exactly the documented order.
template <int32_t N, typename Source>
inline void conv_f32_outputs(const ConvGeometry& g, const float* weights, const float* bias,
                             int32_t o0, Source source, float* out) {
  const int64_t o_stride = int64_t{g.kernel_h} * g.kernel_w * g.in_c;
  float acc[static_cast<size_t>(N)];
  for (int32_t k = 0; k < N; ++k) acc[k] = bias[o0 + k];
  for (int32_t u = 0; u < g.kernel_h; ++u) {
    for (int32_t v = 0; v < g.kernel_w; ++v) {
      const float* px = source(u, v);
      if (px == nullptr) continue;
      const float* w = weights + o0 * o_stride + (int64_t{u} * g.kernel_w + v) * g.in_c;
      for (int32_t c = 0; c < g.in_c; ++c) {
        const float xc = px[c];
        for (int32_t k = 0; k < N; ++k) acc[k] += w[k * o_stride + c] * xc;
      }
    }
  }
  for (int32_t k = 0; k < N; ++k) out[o0 + k] = apply_activation_f32(acc[k], g.activation, g.alpha);
}

/// One output pixel: blocks of 8 outputs, the remainder one at a time.
template <typename Source>
inline void conv_f32_pixel(const ConvGeometry& g, const float* weights, const float* bias,
                           Source source, float* out) {
  int32_t o = 0;
  for (; o + 8 <= g.out_c; o += 8) conv_f32_outputs<8>(g, weights, bias, o, source, out);
  for (; o < g.out_c; ++o) conv_f32_outputs<1>(g, weights, bias, o, source, out);
}

}  // namespace deeptam

#endif  // DEEPTAM_LIB_KERNELS_PARAMS_CONV_H_
