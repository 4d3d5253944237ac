// The add op (OpType::kAdd, deeptam/ops.h): element-wise sum of 2..4 equally shaped inputs, no
// activation. s8: the last input is an s32 table [num_summands + 1, 2] of (mult, shift): one row
// per summand (rescale to the common sum scale) and a last row for the output
// (lib/kernels/params/add.h).
#include <cstdint>

#include "lib/kernels/reference_kernels.h"
#include "lib/ops/op.h"

namespace deeptam {
namespace internal {
namespace {

Status check_add(const OpCheck& c) {
  const TensorInfo& x = c.in[0];
  const TensorInfo& y = c.out[0];
  int32_t summands = c.op.num_inputs;
  if (x.dtype == DType::kF32) {
    DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 2, 4, 1));
  } else if (x.dtype == DType::kS8) {
    DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 3, 5, 1));
    summands -= 1;
    DEEPTAM_RETURN_IF_ERROR(need_per_tensor_s8_out(c, y));
    DEEPTAM_RETURN_IF_ERROR(check_requant_table(c, summands, summands + 1, 2, "rescale table"));
  } else {
    return fail(c, "input '%.48s' dtype %s not supported", x.name, dtype_name(x.dtype));
  }
  for (int32_t i = 0; i < summands; ++i) {
    DEEPTAM_RETURN_IF_ERROR(need_dtype(c, c.in[i], "summand", x.dtype));
    if (!same_dims(c.in[i], x)) {
      return fail(c, "input %d dims %s do not match input 0 dims %s", i, DimsStr(c.in[i]).s,
                  DimsStr(x).s);
    }
  }
  DEEPTAM_RETURN_IF_ERROR(need_dtype(c, y, "output", x.dtype));
  DEEPTAM_RETURN_IF_ERROR(need_same_dims(c, y, x, "output"));
  return attrs_zero_from(c, 0);
}

// clang-format off: one row per kernel reads better than wrapped initializers.
constexpr KernelEntry kS8[] = {DEEPTAM_REF_ENTRY(add_s8_reference)};
constexpr KernelEntry kF32[] = {DEEPTAM_REF_ENTRY(add_f32_reference)};
// clang-format on

}  // namespace

extern const OpDef kAddOp = {check_add, nullptr, false, {ref_list(kS8), ref_list(kF32)}};

}  // namespace internal
}  // namespace deeptam
