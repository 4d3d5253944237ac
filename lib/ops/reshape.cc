// The reshape op (OpType::kReshape, deeptam/ops.h): Same bytes, new shape (contiguous tensors
// only). Resolved as a view by the planner.
#include <cstdint>

#include "lib/kernels/reference_kernels.h"
#include "lib/ops/op.h"

namespace deeptam {
namespace internal {
namespace {

Status check_reshape(const OpCheck& c) {
  DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 1, 1, 1));
  const TensorInfo& x = c.in[0];
  const TensorInfo& y = c.out[0];
  if (x.elements() != y.elements()) {
    return fail(c, "output dims %s hold %lld elements, input dims %s hold %lld", DimsStr(y).s,
                static_cast<long long>(y.elements()), DimsStr(x).s,
                static_cast<long long>(x.elements()));
  }
  if (x.quant.count > 1 || y.quant.count > 1) {
    return fail(c, "per-channel quantized tensors cannot be reshaped");
  }
  DEEPTAM_RETURN_IF_ERROR(need_same_quant(c, x, y));
  return attrs_zero_from(c, 0);
}

// clang-format off: one row per kernel reads better than wrapped initializers.
constexpr KernelEntry kS8[] = {DEEPTAM_REF_ENTRY(reshape_s8_reference)};
constexpr KernelEntry kF32[] = {DEEPTAM_REF_ENTRY(reshape_f32_reference)};
// clang-format on

}  // namespace

extern const OpDef kReshapeOp = {check_reshape, nullptr, false, {ref_list(kS8), ref_list(kF32)}};

}  // namespace internal
}  // namespace deeptam
