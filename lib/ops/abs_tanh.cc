// The abs_tanh op (OpType::kAbsTanh, deeptam/ops.h): y = |tanh(x)| (fixed-band output). s8: input
// 1 is an s8 lookup table [256] indexed by q + 128.
#include <cstdint>

#include "lib/kernels/reference_kernels.h"
#include "lib/ops/op.h"

namespace deeptam {
namespace internal {
namespace {

Status check_abs_tanh(const OpCheck& c) {
  const TensorInfo& x = c.in[0];
  const TensorInfo& y = c.out[0];
  if (x.dtype == DType::kF32) {
    DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 1, 1, 1));
  } else if (x.dtype == DType::kS8) {
    DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 2, 2, 1));
    const TensorInfo& t = c.in[1];
    DEEPTAM_RETURN_IF_ERROR(need_constant(c, t, "lookup table"));
    DEEPTAM_RETURN_IF_ERROR(need_dtype(c, t, "lookup table", DType::kS8));
    if (t.rank != 1 || t.dims[0] != 256) {
      return fail(c, "lookup table '%.48s' dims %s (expected [256])", t.name, DimsStr(t).s);
    }
  } else {
    return fail(c, "input '%.48s' dtype %s not supported", x.name, dtype_name(x.dtype));
  }
  DEEPTAM_RETURN_IF_ERROR(need_dtype(c, y, "output", x.dtype));
  DEEPTAM_RETURN_IF_ERROR(need_same_dims(c, y, x, "output"));
  return attrs_zero_from(c, 0);
}

// clang-format off: one row per kernel reads better than wrapped initializers.
constexpr KernelEntry kS8[] = {DEEPTAM_REF_ENTRY(abs_tanh_s8_reference)};
constexpr KernelEntry kF32[] = {DEEPTAM_REF_ENTRY(abs_tanh_f32_reference)};
// clang-format on

}  // namespace

extern const OpDef kAbsTanhOp = {check_abs_tanh, nullptr, false, {ref_list(kS8), ref_list(kF32)}};

}  // namespace internal
}  // namespace deeptam
