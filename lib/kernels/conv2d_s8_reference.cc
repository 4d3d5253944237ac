// conv2d_s8_reference: 2-D convolution (cross-correlation), int8 in/out, exact int32 accumulator.
// Layouts: x NHWC s8 or u8 (pixel_stride >= C), weights OHWI [Cout, kh, kw, Cin] s8 symmetric
// per output channel, bias s32 [Cout], requant s32 [Cout, 4] = RequantChannel, y NHWC s8
// (pixel_stride >= Cout). ISA: reference (scalar).
//   acc[o] = bias[o] + sum_{u,v,c} w[o,u,v,c] * (x[c, oy*sh + u - pt, ox*sw + v - pl] - zp_in[c])
//   y[o]   = requant_s8_act(acc[o], table[o], zp_out, qmin, 127), qmin = zp_out for kRelu else -128
// Padded taps are skipped: they would hold zp_in, which contributes nothing.
// supports(): x s8/u8 with per-tensor or per-channel (count == C, axis 3) zero points, output s8
// per tensor, any strides >= 1, pads >= 0, output size = floor((in + pads - k) / s) + 1.
// Workspace: 0 bytes. Requantization matches lib/kernels/requant.h.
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
            const int32_t iy = oy * g.stride_h + u - g.pad_top;
            if (iy < 0 || iy >= g.in_h) continue;
            for (int32_t v = 0; v < g.kernel_w; ++v) {
              const int32_t ix = ox * g.stride_w + v - g.pad_left;
              if (ix < 0 || ix >= g.in_w) continue;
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

bool conv2d_s8_reference_supports(const KernelCall& call) {
  ConvGeometry g;
  return conv_geometry(call, /*transposed=*/false, /*s8=*/true, &g) && conv_s8_types_ok(call);
}

size_t conv2d_s8_reference_workspace(const KernelCall&) { return 0; }

Status conv2d_s8_reference(const KernelCall& call) {
  ConvGeometry g;
  if (!conv_geometry(call, false, true, &g) || !conv_s8_types_ok(call)) {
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
