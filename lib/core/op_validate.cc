// ModelView::parse's op checks: each op's own, from its op file (lib/ops/<op>.cc).
#include "lib/core/op_validate.h"

#include "lib/ops/op.h"

namespace deeptam {
namespace internal {

Status validate_op(const ModelView& model, int32_t index, const OpInfo& op, ErrorInfo* err,
                   uint64_t* table_memo) {
  OpCheck c{model, index, op, err, {}, {}, table_memo};
  for (int32_t i = 0; i < op.num_inputs; ++i) c.in[i] = model.tensor(op.inputs[i]);
  for (int32_t i = 0; i < op.num_outputs; ++i) c.out[i] = model.tensor(op.outputs[i]);
  if (op.num_inputs < 1) return fail(c, "no inputs");
  const OpDef* def = op_def(op.type);
  if (def == nullptr) return fail(c, "invalid op type");
  return def->validate(c);
}

}  // namespace internal
}  // namespace deeptam
