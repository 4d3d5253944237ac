// fc_s8_reference: fully connected (dense) layer, int8 in/out, exact int32 accumulator.
// Layouts: x NHWC s8 or u8 of any shape (pixel_stride >= C; per-tensor or per-channel zero
// points), weights [Nout, 1, 1, Nin] s8 symmetric per output channel, bias s32 [Nout], requant
// s32 [Nout, 4], y [N, 1, 1, Nout] s8. ISA: reference (scalar).
// The input is flattened per attrs[kFlattenOrder]: kNhwc (memory order (y*W + x)*C + c) or
// kChannelMajor (c*H*W + y*W + x, TF NCHW flatten as DeepTAM motion_fc1).
//   acc[o] = bias[o] + sum_k w[o, k] * (x_flat[k] - zp_in[channel of k])
//   y[o]   = requant_s8_act(acc[o], table[o], zp_out, qmin, 127), qmin = zp_out for kRelu
// supports(): Nin = H*W*C; activation in attrs[kFcActivation]. Workspace: 0 bytes.
// Requantization matches lib/kernels/requant.h.
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/conv.h"
#include "lib/kernels/params/fc.h"
#include "lib/kernels/reference_kernels.h"
#include "lib/kernels/requant.h"

namespace deeptam {
namespace {

template <typename T>
void run(const KernelCall& call, const FcGeometry& g) {
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const int8_t* weights = call.inputs[1].as<const int8_t>();
  const int32_t* bias = call.inputs[2].as<const int32_t>();
  const int32_t* table = call.inputs[3].as<const int32_t>();
  const int32_t zp_out = y.zero_point();
  const int32_t qmin = activation_qmin(g.activation, zp_out);
  int32_t c0 = 0, c1 = 0;
  tile_channels(call, g.out_features, &c0, &c1);
  for (int32_t b = 0; b < g.batch; ++b) {
    int8_t* out = y.pixel<int8_t>(b, 0, 0);
    for (int32_t o = c0; o < c1; ++o) {
      const int8_t* w = weights + int64_t{o} * g.in_features;
      int64_t acc = bias[o];
      for (int32_t iy = 0; iy < g.in_h; ++iy) {
        for (int32_t ix = 0; ix < g.in_w; ++ix) {
          const T* px = x.pixel<const T>(b, iy, ix);
          for (int32_t c = 0; c < g.in_c; ++c) {
            acc += int32_t{w[fc_flat_index(g, iy, ix, c)]} *
                   (int32_t{px[c]} - quant_zero_point(x.quant, c));
          }
        }
      }
      out[o] = requant_s8_act(wrap_s32(acc), requant_channel(table, o), zp_out, qmin, 127);
    }
  }
}

}  // namespace

bool fc_s8_reference_supports(const KernelCall& call) {
  FcGeometry g;
  return fc_geometry(call, /*s8=*/true, &g) && conv_s8_types_ok(call);
}

size_t fc_s8_reference_workspace(const KernelCall&) { return 0; }

Status fc_s8_reference(const KernelCall& call) {
  FcGeometry g;
  if (!fc_geometry(call, true, &g) || !conv_s8_types_ok(call)) return Status::kInvalidArgument;
  if (call.inputs[0].dtype == DType::kU8) {
    run<uint8_t>(call, g);
  } else {
    run<int8_t>(call, g);
  }
  return Status::kOk;
}

}  // namespace deeptam
