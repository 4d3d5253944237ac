// The crop op (OpType::kCrop, deeptam/ops.h): Top-left crop: output shape <= input shape; attrs
// kOffsetY, kOffsetX (0 in DeepTAM).
#include <cstdint>

#include "lib/kernels/reference_kernels.h"
#include "lib/ops/op.h"

namespace deeptam {
namespace internal {
namespace {

Status check_crop(const OpCheck& c) {
  DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 1, 1, 1));
  const TensorInfo& x = c.in[0];
  const TensorInfo& y = c.out[0];
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, x, "input", 4));
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, y, "output", 4));
  DEEPTAM_RETURN_IF_ERROR(need_same_quant(c, x, y));
  const int64_t oy = c.op.attrs[attr::kOffsetY], ox = c.op.attrs[attr::kOffsetX];
  if (oy < 0 || ox < 0)
    return fail(c, "offsets (%lld, %lld) negative", static_cast<long long>(oy),
                static_cast<long long>(ox));
  if (y.dims[0] != x.dims[0] || y.dims[3] != x.dims[3] || oy + y.dims[1] > x.dims[1] ||
      ox + y.dims[2] > x.dims[2]) {
    return fail(c, "output dims %s at offset (%lld, %lld) do not fit in input dims %s",
                DimsStr(y).s, static_cast<long long>(oy), static_cast<long long>(ox), DimsStr(x).s);
  }
  return attrs_zero_from(c, 2);
}

// clang-format off: one row per kernel reads better than wrapped initializers.
constexpr KernelEntry kS8[] = {DEEPTAM_REF_ENTRY(crop_s8_reference)};
constexpr KernelEntry kF32[] = {DEEPTAM_REF_ENTRY(crop_f32_reference)};
// clang-format on

}  // namespace

extern const OpDef kCropOp = {check_crop, nullptr, false, {ref_list(kS8), ref_list(kF32)}};

}  // namespace internal
}  // namespace deeptam
