// The concat op (OpType::kConcat, deeptam/ops.h): Channel concat of 2..8 inputs with equal N, H,
// W. Zero-copy when the planner can alias.
#include <cstdint>
#include <cstring>

#include "lib/kernels/reference_kernels.h"
#include "lib/ops/op.h"

namespace deeptam {
namespace internal {
namespace {

Status check_concat(const OpCheck& c) {
  DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 2, kMaxOpInputs, 1));
  const TensorInfo& y = c.out[0];
  if (y.rank < 1) return fail(c, "output '%.48s' has rank 0", y.name);
  const int32_t axis = y.rank - 1;
  if (c.op.attrs[attr::kAxis] != axis) {
    return fail(c, "axis %d (channel concat: expected %d)", c.op.attrs[attr::kAxis], axis);
  }
  if (y.dtype != DType::kS8 && y.dtype != DType::kF32) {
    return fail(c, "output dtype %s not supported", dtype_name(y.dtype));
  }
  int64_t sum = 0;
  for (int32_t i = 0; i < c.op.num_inputs; ++i) {
    const TensorInfo& x = c.in[i];
    DEEPTAM_RETURN_IF_ERROR(need_dtype(c, x, "input", y.dtype));
    DEEPTAM_RETURN_IF_ERROR(need_rank(c, x, "input", y.rank));
    for (int d = 0; d < axis; ++d) {
      if (x.dims[d] != y.dims[d]) {
        return fail(c, "input %d dims %s do not match output dims %s outside the channel axis", i,
                    DimsStr(x).s, DimsStr(y).s);
      }
    }
    if (y.dtype == DType::kS8) {
      if (x.quant.count == 0) return fail(c, "input %d '%.48s' has no quantization", i, x.name);
      // Zero-copy: each input is a channel slice of the output and shares its params.
      if (y.quant.count > 1 && y.quant.axis != axis) {
        return fail(c, "output per-channel quantization must be on the channel axis");
      }
      if (x.quant.count > 1 && x.quant.axis != axis) {
        return fail(c, "input %d per-channel quantization must be on the channel axis", i);
      }
      // Both per tensor: one comparison (a hostile channel count must not cost a loop).
      const int64_t n = x.quant.count == 1 && y.quant.count == 1 ? 1 : x.dims[axis];
      for (int64_t k = 0; k < n; ++k) {
        const int64_t j = sum + k < y.dims[axis] ? sum + k : 0;
        const float sx = q_scale(x.quant, k), sy = q_scale(y.quant, y.quant.count == 1 ? 0 : j);
        if (std::memcmp(&sx, &sy, sizeof sx) != 0 ||
            q_zp(x.quant, k) != q_zp(y.quant, y.quant.count == 1 ? 0 : j)) {
          return fail(c, "input %d '%.48s' quantization differs from the output's (channel %lld)",
                      i, x.name, static_cast<long long>(k));
        }
      }
    }
    sum += x.dims[axis];
  }
  if (sum != y.dims[axis]) {
    return fail(c, "output channels %d != sum of input channels %lld", y.dims[axis],
                static_cast<long long>(sum));
  }
  return attrs_zero_from(c, 1);
}

// clang-format off: one row per kernel reads better than wrapped initializers.
constexpr KernelEntry kS8[] = {DEEPTAM_REF_ENTRY(concat_s8_reference)};
constexpr KernelEntry kF32[] = {DEEPTAM_REF_ENTRY(concat_f32_reference)};
// clang-format on

}  // namespace

extern const OpDef kConcatOp = {check_concat, nullptr, false, {ref_list(kS8), ref_list(kF32)}};

}  // namespace internal
}  // namespace deeptam
