// The fc op (OpType::kFullyConnected, deeptam/ops.h).
// inputs: x (any NHWC shape), weights [Nout, 1, 1, Nin], bias, (s8) requant [Nout, 4].
// attrs: kFlattenOrder, kActivation, kAlphaBits. Output [N, 1, 1, Nout].
#include <cstdint>

#include "lib/kernels/params/common.h"
#include "lib/kernels/reference_kernels.h"
#include "lib/ops/op.h"

namespace deeptam {
namespace internal {
namespace {

Status check_fc(const OpCheck& c) {
  if (c.op.num_inputs < 3) return fail(c, "%d inputs (expected 3 or 4)", c.op.num_inputs);
  if (c.op.num_outputs != 1) return fail(c, "%d outputs (expected 1)", c.op.num_outputs);
  const TensorInfo& x = c.in[0];
  const TensorInfo& w = c.in[1];
  const TensorInfo& b = c.in[2];
  const TensorInfo& y = c.out[0];
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, w, "weights", 4));
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, b, "bias", 1));
  const int64_t nout = w.dims[0], nin = w.dims[3];
  DEEPTAM_RETURN_IF_ERROR(check_weighted_dtypes(c, false, nout));
  if (w.dims[1] != 1 || w.dims[2] != 1) {
    return fail(c, "weights dims %s (expected [Nout,1,1,Nin])", DimsStr(w).s);
  }
  if (b.dims[0] != nout) {
    return fail(c, "bias dims %s (expected [%lld])", DimsStr(b).s, static_cast<long long>(nout));
  }
  const TensorView xv = x.view();
  const int64_t flat = int64_t{xv.h} * xv.w * xv.c;
  if (flat != nin) {
    return fail(c, "weights Nin %lld does not equal the flattened input size %lld (input %s)",
                static_cast<long long>(nin), static_cast<long long>(flat), DimsStr(x).s);
  }
  const TensorView yv = y.view();
  if (yv.n != xv.n || yv.h != 1 || yv.w != 1 || yv.c != nout) {
    return fail(c, "output dims %s (expected [%d,1,1,%lld])", DimsStr(y).s, xv.n,
                static_cast<long long>(nout));
  }
  const int32_t order = c.op.attrs[attr::kFlattenOrder];
  if (order != static_cast<int32_t>(FlattenOrder::kNhwc) &&
      order != static_cast<int32_t>(FlattenOrder::kChannelMajor)) {
    return fail(c, "flatten order %d invalid", order);
  }
  DEEPTAM_RETURN_IF_ERROR(check_activation(c, attr::kFcActivation, attr::kFcAlphaBits));
  return attrs_zero_from(c, attr::kFcAlphaBits + 1);
}

int64_t fc_macs(const ModelView& model, const OpInfo& op) {
  const TensorView out = model.tensor(op.outputs[0]).view();
  const TensorInfo w = model.tensor(op.inputs[1]);
  return out.elements() * w.dims[3];
}

// clang-format off: one row per kernel reads better than wrapped initializers.
constexpr KernelEntry kS8[] = {DEEPTAM_REF_TILED_ENTRY(fc_s8_reference, output_channel_tiles)};
constexpr KernelEntry kF32[] = {DEEPTAM_REF_TILED_ENTRY(fc_f32_reference, output_channel_tiles)};
// clang-format on

}  // namespace

extern const OpDef kFullyConnectedOp = {check_fc, fc_macs, true, {ref_list(kS8), ref_list(kF32)}};

}  // namespace internal
}  // namespace deeptam
