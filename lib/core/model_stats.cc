// Static figures of a model, from each op's own counts (lib/ops/<op>.cc).
#include "deeptam/model_stats.h"

#include "lib/ops/op.h"

namespace deeptam {

int64_t op_macs(const ModelView& model, int32_t op) {
  const OpInfo info = model.op(op);
  const internal::OpDef* def = internal::op_def(info.type);
  return def != nullptr && def->macs != nullptr ? def->macs(model, info) : 0;
}

int64_t op_params(const ModelView& model, int32_t op) {
  const OpInfo info = model.op(op);
  if (!op_has_weights(info.type)) return 0;
  return model.tensor(info.inputs[1]).elements() + model.tensor(info.inputs[2]).elements();
}

ModelStats model_stats(const ModelView& model) {
  ModelStats s;
  for (int32_t i = 0; i < model.num_ops(); ++i) {
    s.params += op_params(model, i);
    s.macs += op_macs(model, i);
  }
  for (int32_t t = 0; t < model.num_tensors(); ++t) {
    const TensorInfo ti = model.tensor(t);
    if (ti.is_constant) s.weight_bytes += static_cast<int64_t>(ti.data_bytes);
  }
  return s;
}

}  // namespace deeptam
