// The tconv2d op (OpType::kTConv2d, deeptam/ops.h): transposed conv in scatter form,
// y[o, sh*i + u - pad_top, sw*j + v - pad_left] += W[o,u,v,c] x[c,i,j]; contributions outside
// the output tensor are dropped (TF SAME k4 s2: pad_top = pad_left = 1).
// inputs and attrs as conv2d (kPadBottom/kPadRight unused, must be 0).
#include <cstdint>

#include "lib/kernels/params/common.h"
#include "lib/kernels/reference_kernels.h"
#include "lib/ops/op.h"

namespace deeptam {
namespace internal {
namespace {

Status check_tconv2d(const OpCheck& c) {
  ConvGeometry g;
  DEEPTAM_RETURN_IF_ERROR(check_conv_common(c, true, &g));
  const TensorInfo& x = c.in[0];
  const TensorInfo& w = c.in[1];
  const TensorInfo& y = c.out[0];
  if (g.pb != 0 || g.pr != 0) {
    return fail(c, "pad_bottom %lld / pad_right %lld must be 0 (implied by the output size)",
                static_cast<long long>(g.pb), static_cast<long long>(g.pr));
  }
  // Scatter form: the full output extent is (in-1)*s + k; the crop starts at pad_top/pad_left.
  const int64_t max_h = (g.h - 1) * g.sh + g.kh - g.pt, max_w = (g.w - 1) * g.sw + g.kw - g.pl;
  if (y.dims[0] != g.n || y.dims[3] != g.cout || y.dims[1] > max_h || y.dims[2] > max_w) {
    return fail(c,
                "output dims %s inconsistent with input %s, weights %s, strides %lldx%lld "
                "(need N=%lld, H<=%lld, W<=%lld, C=%lld)",
                DimsStr(y).s, DimsStr(x).s, DimsStr(w).s, static_cast<long long>(g.sh),
                static_cast<long long>(g.sw), static_cast<long long>(g.n),
                static_cast<long long>(max_h), static_cast<long long>(max_w),
                static_cast<long long>(g.cout));
  }
  return Status::kOk;
}

int64_t tconv2d_macs(const ModelView& model, const OpInfo& op) {
  const TensorView in = model.tensor(op.inputs[0]).view();
  const TensorInfo w = model.tensor(op.inputs[1]);
  return in.elements() * w.dims[0] * w.dims[1] * w.dims[2];
}

// clang-format off: one row per kernel reads better than wrapped initializers.
constexpr KernelEntry kS8[] = {DEEPTAM_REF_TILED_ENTRY(tconv2d_s8_reference, output_row_tiles)};
constexpr KernelEntry kF32[] = {DEEPTAM_REF_TILED_ENTRY(tconv2d_f32_reference, output_row_tiles)};
// clang-format on

}  // namespace

extern const OpDef kTConv2dOp = {
    check_tconv2d, tconv2d_macs, true, {ref_list(kS8), ref_list(kF32)}};

}  // namespace internal
}  // namespace deeptam
