#include "deeptam/model_stats.h"

namespace deeptam {

int64_t op_macs(const ModelView& model, int32_t op) {
  const OpInfo info = model.op(op);
  switch (info.type) {
    case OpType::kConv2d: {
      const TensorView out = model.tensor(info.outputs[0]).view();
      const TensorInfo w = model.tensor(info.inputs[1]);  // OHWI
      return out.elements() * w.dims[1] * w.dims[2] * w.dims[3];
    }
    case OpType::kTConv2d: {
      const TensorView in = model.tensor(info.inputs[0]).view();
      const TensorInfo w = model.tensor(info.inputs[1]);
      return in.elements() * w.dims[0] * w.dims[1] * w.dims[2];
    }
    case OpType::kFullyConnected: {
      const TensorView out = model.tensor(info.outputs[0]).view();
      const TensorInfo w = model.tensor(info.inputs[1]);
      return out.elements() * w.dims[3];
    }
    default:
      return 0;
  }
}

int64_t op_params(const ModelView& model, int32_t op) {
  const OpInfo info = model.op(op);
  if (info.type != OpType::kConv2d && info.type != OpType::kTConv2d &&
      info.type != OpType::kFullyConnected) {
    return 0;
  }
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
