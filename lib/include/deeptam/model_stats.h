// Static figures of a model: parameters, multiply-accumulates, constant bytes.
#ifndef DEEPTAM_MODEL_STATS_H_
#define DEEPTAM_MODEL_STATS_H_

#include <cstdint>

#include "deeptam/model.h"

namespace deeptam {

struct ModelStats {
  int64_t params = 0;        ///< weight and bias elements of conv2d, tconv2d and fc ops
  int64_t macs = 0;          ///< multiply-accumulates of one run (batch as in the model)
  int64_t weight_bytes = 0;  ///< bytes of all constant tensors (weights, biases, tables)
};

/// MACs of op i, as its op file counts them: conv2d N*Ho*Wo*kh*kw*Cin*Cout, tconv2d
/// N*Hi*Wi*kh*kw*Cin*Cout, fc Nin*Nout*N; other ops 0.
int64_t op_macs(const ModelView& model, int32_t op);
/// Weight + bias elements of op i (0 for ops without weights).
int64_t op_params(const ModelView& model, int32_t op);
ModelStats model_stats(const ModelView& model);

}  // namespace deeptam

#endif  // DEEPTAM_MODEL_STATS_H_
