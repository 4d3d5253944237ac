// conv2d_f32_reference: 2-D convolution (cross-correlation) in float32, the accuracy reference.
// Layouts: x NHWC f32 (pixel_stride >= C), weights OHWI [Cout, kh, kw, Cin] f32, bias f32
// [Cout], y NHWC f32 (pixel_stride >= Cout). ISA: reference (scalar).
//   y[o] = act(bias[o] + sum_{u,v,c} w[o,u,v,c] * x[c, oy*sh + u - pt, ox*sw + v - pl])
// Padded taps are zero. Accumulation in float, order: bias, then u, v, c ascending (eight
// outputs at a time, each in that order: params/conv.h conv_f32_pixel).
// act: none, relu, or leaky (alpha = float bits of attrs[kAlphaBits]).
// supports(): strides >= 1, pads >= 0, output size = floor((in + pads - k) / s) + 1.
// Workspace: 0 bytes. No requantization (float), so requant.h does not apply.
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/conv.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

bool conv2d_f32_reference_supports(const KernelCall& call) {
  ConvGeometry g;
  return conv_geometry(call, /*transposed=*/false, /*s8=*/false, &g) && conv_f32_types_ok(call);
}

size_t conv2d_f32_reference_workspace(const KernelCall&) { return 0; }

Status conv2d_f32_reference(const KernelCall& call) {
  ConvGeometry g;
  if (!conv_geometry(call, false, false, &g) || !conv_f32_types_ok(call)) {
    return Status::kInvalidArgument;
  }
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const float* weights = call.inputs[1].as<const float>();
  const float* bias = call.inputs[2].as<const float>();
  for (int32_t b = 0; b < g.batch; ++b) {
    int32_t y0 = 0, y1 = 0;
    if (!tile_rows(call, b, g.out_h, &y0, &y1)) continue;
    for (int32_t oy = y0; oy < y1; ++oy) {
      for (int32_t ox = 0; ox < g.out_w; ++ox) {
        const auto source = [&](int32_t u, int32_t v) {
          return conv_f32_source(g, x, /*transposed=*/false, b, oy, ox, u, v);
        };
        conv_f32_pixel(g, weights, bias, source, y.pixel<float>(b, oy, ox));
      }
    }
  }
  return Status::kOk;
}

}  // namespace deeptam
