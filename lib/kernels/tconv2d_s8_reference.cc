// tconv2d_s8_reference: transposed 2-D convolution (scatter form of lib/ops/tconv2d.cc), int8
// in/out. Layouts: x NHWC s8 or u8 (pixel_stride >= Cin), weights OHWI [Cout, kh, kw, Cin] s8
// symmetric per output channel (quant axis 0), bias s32 [Cout], requant s32 [Cout, 4] =
// RequantChannel, y NHWC s8 (pixel_stride >= Cout); the output size is the output view's. ISA:
// reference. Scatter definition: y[o, sh*i + u - pt, sw*j + v - pl] += w[o,u,v,c] * (x[c,i,j] -
// zp_in[c]), contributions outside y are dropped. Computed as the equivalent gather: output (Y, X)
// takes the taps (u, v) with (Y + pt - u) divisible by sh, i = (Y + pt - u) / sh in [0, H) (same
// for X).
//   acc[o] = bias[o] + sum over those taps;  y = requant_s8_act(acc, table[o], zp_out, qmin, 127)
// supports(): as conv2d_s8, plus pad_bottom == pad_right == 0 (unused by the scatter form).
// Workspace: 0 bytes (gather needs no int32 scratch). Requantization matches
// lib/kernels/requant.h.
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/conv.h"
#include "lib/kernels/reference_kernels.h"
#include "lib/kernels/requant.h"

namespace deeptam {
namespace {

template <typename T>
void run(const KernelCall& call, const ConvGeometry& g) {
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const int8_t* weights = call.inputs[1].as<const int8_t>();
  const int32_t* bias = call.inputs[2].as<const int32_t>();
  const int32_t* table = call.inputs[3].as<const int32_t>();
  const int32_t zp_out = y.zero_point();
  const int32_t qmin = activation_qmin(g.activation, zp_out);
  for (int32_t b = 0; b < g.batch; ++b) {
    int32_t y0 = 0, y1 = 0;
    if (!tile_rows(call, b, g.out_h, &y0, &y1)) continue;
    for (int32_t oy = y0; oy < y1; ++oy) {
      for (int32_t ox = 0; ox < g.out_w; ++ox) {
        int8_t* out = y.pixel<int8_t>(b, oy, ox);
        for (int32_t o = 0; o < g.out_c; ++o) {
          int64_t acc = bias[o];
          for (int32_t u = 0; u < g.kernel_h; ++u) {
            const int32_t iy = tconv_source_index(oy, u, g.stride_h, g.pad_top, g.in_h);
            if (iy < 0) continue;
            for (int32_t v = 0; v < g.kernel_w; ++v) {
              const int32_t ix = tconv_source_index(ox, v, g.stride_w, g.pad_left, g.in_w);
              if (ix < 0) continue;
              const T* px = x.pixel<const T>(b, iy, ix);
              const int8_t* w = weights + ((int64_t{o} * g.kernel_h + u) * g.kernel_w + v) * g.in_c;
              for (int32_t c = 0; c < g.in_c; ++c) {
                acc += int32_t{w[c]} * (int32_t{px[c]} - quant_zero_point(x.quant, c));
              }
            }
          }
          out[o] = requant_s8_act(wrap_s32(acc), requant_channel(table, o), zp_out, qmin, 127);
        }
      }
    }
  }
}

}  // namespace

bool tconv2d_s8_reference_supports(const KernelCall& call) {
  ConvGeometry g;
  return conv_geometry(call, /*transposed=*/true, /*s8=*/true, &g) && conv_s8_types_ok(call);
}

size_t tconv2d_s8_reference_workspace(const KernelCall&) { return 0; }

Status tconv2d_s8_reference(const KernelCall& call) {
  ConvGeometry g;
  if (!conv_geometry(call, true, true, &g) || !conv_s8_types_ok(call)) {
    return Status::kInvalidArgument;
  }
  if (call.inputs[0].dtype == DType::kU8) {
    run<uint8_t>(call, g);
  } else {
    run<int8_t>(call, g);
  }
  return Status::kOk;
}

}  // namespace deeptam
