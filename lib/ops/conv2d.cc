// The conv2d op (OpType::kConv2d, deeptam/ops.h).
// inputs: x, weights OHWI, bias [Cout], (s8 only) requant s32 [Cout, 4].
// attrs: kStrideH, kStrideW, kPadTop, kPadBottom, kPadLeft, kPadRight, kActivation, kAlphaBits.
// x may be s8 or u8 with per-channel zero points (network inputs); padded taps take the input
// zero point of their channel, so they contribute nothing.
#include <cstdint>
#include <cstring>

#include "lib/kernels/params/common.h"
#include "lib/kernels/reference_kernels.h"
#include "lib/ops/op.h"

namespace deeptam {
namespace internal {
namespace {

Status check_conv2d(const OpCheck& c) {
  ConvGeometry g;
  DEEPTAM_RETURN_IF_ERROR(check_conv_common(c, false, &g));
  const TensorInfo& y = c.out[0];
  if (g.h + g.pt + g.pb < g.kh || g.w + g.pl + g.pr < g.kw) {
    return fail(c, "kernel %lldx%lld larger than the padded input %lldx%lld",
                static_cast<long long>(g.kh), static_cast<long long>(g.kw),
                static_cast<long long>(g.h + g.pt + g.pb),
                static_cast<long long>(g.w + g.pl + g.pr));
  }
  const int64_t want[4] = {g.n, (g.h + g.pt + g.pb - g.kh) / g.sh + 1,
                           (g.w + g.pl + g.pr - g.kw) / g.sw + 1, g.cout};
  const int64_t have[4] = {y.dims[0], y.dims[1], y.dims[2], y.dims[3]};
  if (std::memcmp(want, have, sizeof want) != 0) {
    return fail(c, "output dims %s do not match computed %s", DimsStr(y).s, DimsStr(want, 4).s);
  }
  return Status::kOk;
}

int64_t conv2d_macs(const ModelView& model, const OpInfo& op) {
  const TensorView out = model.tensor(op.outputs[0]).view();
  const TensorInfo w = model.tensor(op.inputs[1]);  // OHWI
  return out.elements() * w.dims[1] * w.dims[2] * w.dims[3];
}

// clang-format off: one row per kernel reads better than wrapped initializers.
constexpr KernelEntry kS8[] = {DEEPTAM_REF_TILED_ENTRY(conv2d_s8_reference, output_row_tiles)};
constexpr KernelEntry kF32[] = {DEEPTAM_REF_TILED_ENTRY(conv2d_f32_reference, output_row_tiles)};
// clang-format on

}  // namespace

extern const OpDef kConv2dOp = {check_conv2d, conv2d_macs, true, {ref_list(kS8), ref_list(kF32)}};

}  // namespace internal
}  // namespace deeptam
