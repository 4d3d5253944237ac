// The softmax op (OpType::kSoftmax, deeptam/ops.h): Softmax over the channel (label) axis. s8
// output scale 1/256, zero point -128; the s8 form takes a second input, the s32 exp table [256]
// (docs/quantization.md).
#include <cstdint>

#include "lib/kernels/reference_kernels.h"
#include "lib/ops/op.h"

namespace deeptam {
namespace internal {
namespace {

Status check_softmax(const OpCheck& c) {
  const bool s8 = c.in[0].dtype == DType::kS8;
  DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, s8 ? 2 : 1, s8 ? 2 : 1, 1));
  if (s8) DEEPTAM_RETURN_IF_ERROR(check_exp_table(c, c.in[1]));
  const TensorInfo& x = c.in[0];
  const TensorInfo& y = c.out[0];
  if (x.rank < 1) return fail(c, "input '%.48s' has rank 0", x.name);
  if (c.op.attrs[attr::kAxis] != x.rank - 1) {
    return fail(c, "axis %d (softmax over the channel axis: expected %d)", c.op.attrs[attr::kAxis],
                x.rank - 1);
  }
  DEEPTAM_RETURN_IF_ERROR(need_same_dims(c, y, x, "output"));
  if (x.dtype == DType::kF32) {
    DEEPTAM_RETURN_IF_ERROR(need_dtype(c, y, "output", DType::kF32));
  } else if (x.dtype == DType::kS8) {
    if (y.dtype == DType::kS8) {
      if (y.quant.count != 1 || y.quant.scale[0] != 1.0f / 256.0f ||
          y.quant.zero_point[0] != -128) {
        return fail(c, "s8 output '%.48s' must have scale 1/256 and zero point -128", y.name);
      }
    } else if (y.dtype != DType::kF32) {
      return fail(c, "output dtype %s not supported", dtype_name(y.dtype));
    }
  } else {
    return fail(c, "input '%.48s' dtype %s not supported", x.name, dtype_name(x.dtype));
  }
  return attrs_zero_from(c, 1);
}

// clang-format off: one row per kernel reads better than wrapped initializers.
constexpr KernelEntry kS8[] = {DEEPTAM_REF_ENTRY(softmax_s8_reference)};
constexpr KernelEntry kF32[] = {DEEPTAM_REF_ENTRY(softmax_f32_reference)};
// clang-format on

}  // namespace

extern const OpDef kSoftmaxOp = {check_softmax, nullptr, false, {ref_list(kS8), ref_list(kF32)}};

}  // namespace internal
}  // namespace deeptam
