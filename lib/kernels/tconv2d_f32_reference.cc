// tconv2d_f32_reference: transposed 2-D convolution (scatter form of lib/ops/tconv2d.cc) in
// float32. Layouts: x NHWC f32 (pixel_stride >= Cin), weights OHWI [Cout, kh, kw, Cin] f32, bias
// f32 [Cout], y NHWC f32 (pixel_stride >= Cout); the output size is the output view's. ISA:
// reference. y[o, sh*i + u - pt, sw*j + v - pl] += w[o,u,v,c] * x[c,i,j] (outside: dropped), then +
// bias, then the activation; computed as a gather (see tconv2d_s8_reference.cc), float accumulation
// starting from the bias, taps u, v, c ascending (params/conv.h conv_f32_pixel). supports():
// strides >= 1, pad_top/left >= 0, pad_bottom == pad_right == 0. Workspace: 0 bytes. Float:
// requant.h does not apply.
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/conv.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

bool tconv2d_f32_reference_supports(const KernelCall& call) {
  ConvGeometry g;
  return conv_geometry(call, /*transposed=*/true, /*s8=*/false, &g) && conv_f32_types_ok(call);
}

size_t tconv2d_f32_reference_workspace(const KernelCall&) { return 0; }

Status tconv2d_f32_reference(const KernelCall& call) {
  ConvGeometry g;
  if (!conv_geometry(call, true, false, &g) || !conv_f32_types_ok(call)) {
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
          return conv_f32_source(g, x, /*transposed=*/true, b, oy, ox, u, v);
        };
        conv_f32_pixel(g, weights, bias, source, y.pixel<float>(b, oy, ox));
      }
    }
  }
  return Status::kOk;
}

}  // namespace deeptam
