// fc_f32_reference: fully connected (dense) layer in float32, the accuracy reference.
// Layouts: x NHWC f32 of any shape (pixel_stride >= C), weights [Nout, 1, 1, Nin] f32, bias f32
// [Nout], y [N, 1, 1, Nout] f32. ISA: reference (scalar). Flatten per attrs[kFlattenOrder]
// (kNhwc or kChannelMajor, see fc_s8_reference.cc).
//   y[o] = act(bias[o] + sum_k w[o, k] * x_flat[k]), float accumulation in input memory order.
// supports(): Nin = H*W*C. Workspace: 0 bytes. Float: requant.h does not apply.
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/conv.h"
#include "lib/kernels/params/fc.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

bool fc_f32_reference_supports(const KernelCall& call) {
  FcGeometry g;
  return fc_geometry(call, /*s8=*/false, &g) && conv_f32_types_ok(call);
}

size_t fc_f32_reference_workspace(const KernelCall&) { return 0; }

Status fc_f32_reference(const KernelCall& call) {
  FcGeometry g;
  if (!fc_geometry(call, false, &g) || !conv_f32_types_ok(call)) return Status::kInvalidArgument;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const float* weights = call.inputs[1].as<const float>();
  const float* bias = call.inputs[2].as<const float>();
  int32_t c0 = 0, c1 = 0;
  tile_channels(call, g.out_features, &c0, &c1);
  for (int32_t b = 0; b < g.batch; ++b) {
    float* out = y.pixel<float>(b, 0, 0);
    for (int32_t o = c0; o < c1; ++o) {
      const float* w = weights + int64_t{o} * g.in_features;
      float acc = bias[o];
      for (int32_t iy = 0; iy < g.in_h; ++iy) {
        for (int32_t ix = 0; ix < g.in_w; ++ix) {
          const float* px = x.pixel<const float>(b, iy, ix);
          for (int32_t c = 0; c < g.in_c; ++c) acc += w[fc_flat_index(g, iy, ix, c)] * px[c];
        }
      }
      out[o] = apply_activation_f32(acc, g.activation, g.alpha);
    }
  }
  return Status::kOk;
}

}  // namespace deeptam
