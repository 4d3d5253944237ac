// The resize_nearest op (OpType::kResizeNearest, deeptam/ops.h): decimation
// out[y, x] = in[fy*y, fx*x] (TF 1.4 resize_nearest, align_corners=false, halving).
// attrs: kFactorY, kFactorX.
#include <cstdint>

#include "lib/kernels/reference_kernels.h"
#include "lib/ops/op.h"

namespace deeptam {
namespace internal {
namespace {

Status check_resize_nearest(const OpCheck& c) {
  DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 1, 1, 1));
  const TensorInfo& x = c.in[0];
  const TensorInfo& y = c.out[0];
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, x, "input", 4));
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, y, "output", 4));
  DEEPTAM_RETURN_IF_ERROR(need_same_quant(c, x, y));
  const int64_t fy = c.op.attrs[attr::kFactorY], fx = c.op.attrs[attr::kFactorX];
  if (fy < 1 || fx < 1) {
    return fail(c, "factors %lldx%lld (must be >= 1)", static_cast<long long>(fy),
                static_cast<long long>(fx));
  }
  // out = floor(in / f) or ceil(in / f); either way every sample f*(out-1) lies inside.
  const auto ok = [](int64_t in, int64_t out, int64_t f) {
    return out == in / f || out == (in + f - 1) / f;
  };
  if (y.dims[0] != x.dims[0] || y.dims[3] != x.dims[3] || !ok(x.dims[1], y.dims[1], fy) ||
      !ok(x.dims[2], y.dims[2], fx)) {
    return fail(c, "output dims %s inconsistent with input dims %s and factors %lldx%lld",
                DimsStr(y).s, DimsStr(x).s, static_cast<long long>(fy), static_cast<long long>(fx));
  }
  return attrs_zero_from(c, 2);
}

// clang-format off: one row per kernel reads better than wrapped initializers.
constexpr KernelEntry kS8[] = {DEEPTAM_REF_ENTRY(resize_nearest_s8_reference)};
constexpr KernelEntry kF32[] = {DEEPTAM_REF_ENTRY(resize_nearest_f32_reference)};
// clang-format on

}  // namespace

extern const OpDef kResizeNearestOp = {
    check_resize_nearest, nullptr, false, {ref_list(kS8), ref_list(kF32)}};

}  // namespace internal
}  // namespace deeptam
