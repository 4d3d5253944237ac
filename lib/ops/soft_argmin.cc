// The soft_argmin op (OpType::kSoftArgmin, deeptam/ops.h):
// out = m * sum_l softmax(-L)_l * labels[l] over the channel axis of L.
// inputs: L [N,H,W,K], labels f32 [K] (constant), optional per-pixel multiplier m [N,H,W,1],
// and for s8 L a last input, the s32 exp table [256].
#include <cstdint>
#include <cstring>

#include "lib/kernels/reference_kernels.h"
#include "lib/ops/op.h"

namespace deeptam {
namespace internal {
namespace {

Status check_soft_argmin(const OpCheck& c) {
  // f32: L, labels[, m]; s8: L, labels[, m], exp table.
  const bool s8 = c.in[0].dtype == DType::kS8;
  DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, s8 ? 3 : 2, s8 ? 4 : 3, 1));
  if (s8) DEEPTAM_RETURN_IF_ERROR(check_exp_table(c, c.in[c.op.num_inputs - 1]));
  const bool has_m = c.op.num_inputs == (s8 ? 4 : 3);
  const TensorInfo& l = c.in[0];
  const TensorInfo& labels = c.in[1];
  const TensorInfo& y = c.out[0];
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, l, "input", 4));
  if (l.dtype != DType::kF32 && l.dtype != DType::kS8) {
    return fail(c, "input '%.48s' dtype %s not supported", l.name, dtype_name(l.dtype));
  }
  DEEPTAM_RETURN_IF_ERROR(need_constant(c, labels, "labels"));
  DEEPTAM_RETURN_IF_ERROR(need_dtype(c, labels, "labels", DType::kF32));
  if (labels.rank != 1 || labels.dims[0] != l.dims[3]) {
    return fail(c, "labels dims %s (expected [%d])", DimsStr(labels).s, l.dims[3]);
  }
  const int64_t want[4] = {l.dims[0], l.dims[1], l.dims[2], 1};
  const DType want_dt[2] = {DType::kF32, l.dtype};
  const TensorInfo* checks[2] = {&y, has_m ? &c.in[2] : nullptr};
  const char* what[2] = {"output", "multiplier"};
  for (int i = 0; i < 2; ++i) {
    if (checks[i] == nullptr) continue;
    const TensorInfo& t = *checks[i];
    if (t.dtype != want_dt[0] && t.dtype != want_dt[1]) {
      return fail(c, "%s '%.48s' dtype %s not supported", what[i], t.name, dtype_name(t.dtype));
    }
    const int64_t have[4] = {t.dims[0], t.dims[1], t.dims[2], t.dims[3]};
    if (t.rank != 4 || std::memcmp(want, have, sizeof want) != 0) {
      return fail(c, "%s dims %s (expected %s)", what[i], DimsStr(t).s, DimsStr(want, 4).s);
    }
  }
  return attrs_zero_from(c, 0);
}

// clang-format off: one row per kernel reads better than wrapped initializers.
constexpr KernelEntry kS8[] = {DEEPTAM_REF_ENTRY(soft_argmin_s8_reference)};
constexpr KernelEntry kF32[] = {DEEPTAM_REF_ENTRY(soft_argmin_f32_reference)};
// clang-format on

}  // namespace

extern const OpDef kSoftArgminOp = {
    check_soft_argmin, nullptr, false, {ref_list(kS8), ref_list(kF32)}};

}  // namespace internal
}  // namespace deeptam
