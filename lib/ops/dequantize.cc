// The dequantize op (OpType::kDequantize, deeptam/ops.h): s8 -> f32.
#include <cstdint>

#include "lib/kernels/params/common.h"
#include "lib/kernels/reference_kernels.h"
#include "lib/ops/op.h"

namespace deeptam {
namespace internal {
namespace {

Status check_dequantize(const OpCheck& c) {
  DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 1, 1, 1));
  const TensorInfo& x = c.in[0];
  const TensorInfo& y = c.out[0];
  if (x.dtype != DType::kS8 && x.dtype != DType::kU8) {
    return fail(c, "input '%.48s' dtype %s not supported", x.name, dtype_name(x.dtype));
  }
  DEEPTAM_RETURN_IF_ERROR(need_dtype(c, y, "output", DType::kF32));
  if (x.quant.count == 0) return fail(c, "input '%.48s' has no quantization parameters", x.name);
  DEEPTAM_RETURN_IF_ERROR(need_same_dims(c, y, x, "output"));
  return attrs_zero_from(c, 0);
}

// clang-format off: one row per kernel reads better than wrapped initializers.
constexpr KernelEntry kS8[] = {DEEPTAM_REF_TILED_ENTRY(dequantize_s8_reference, output_row_tiles)};
// clang-format on

}  // namespace

extern const OpDef kDequantizeOp = {
    check_dequantize, nullptr, false, {ref_list(kS8), KernelList{}}};

}  // namespace internal
}  // namespace deeptam
