// Geometry of fully connected calls. Static inline only (docs/style.md 2.1).
// Inputs: 0 x [N, H, W, C] (any NHWC shape, pixel_stride >= C), 1 weights [Nout, 1, 1, Nin]
// with Nin = H*W*C (dense), 2 bias [Nout], 3 (s8) requant s32 [Nout, 4]. Output [N, 1, 1, Nout]
// (pixel_stride >= Nout). attrs: kFlattenOrder, kFcActivation, kFcAlphaBits.
#ifndef DEEPTAM_LIB_KERNELS_PARAMS_FC_H_
#define DEEPTAM_LIB_KERNELS_PARAMS_FC_H_

#include <cstdint>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"

namespace deeptam {

struct FcGeometry {
  int32_t batch = 0, in_h = 0, in_w = 0, in_c = 0;
  int32_t in_features = 0, out_features = 0;
  FlattenOrder order = FlattenOrder::kNhwc;
  Activation activation = Activation::kNone;
  float alpha = 0.0f;
};

/// Index of input element (y, x, c) in the flattened feature vector.
static inline int64_t fc_flat_index(const FcGeometry& g, int32_t y, int32_t x, int32_t c) {
  return g.order == FlattenOrder::kChannelMajor ? (int64_t{c} * g.in_h + y) * g.in_w + x
                                                : (int64_t{y} * g.in_w + x) * g.in_c + c;
}

/// Fills `g` and checks shapes and attributes (not dtypes).
static inline bool fc_geometry(const KernelCall& call, bool s8, FcGeometry* g) {
  if (call.inputs == nullptr || call.outputs == nullptr || call.attrs == nullptr) return false;
  if (call.num_inputs != (s8 ? 4 : 3) || call.num_outputs != 1) return false;
  const TensorView& x = call.inputs[0];
  const TensorView& w = call.inputs[1];
  const TensorView& b = call.inputs[2];
  const TensorView& y = call.outputs[0];
  if (!view_shape_ok(x) || !view_dense(w) || !view_dense(b) || !view_shape_ok(y)) return false;
  const int32_t order = call.attrs[attr::kFlattenOrder];
  if (order != static_cast<int32_t>(FlattenOrder::kNhwc) &&
      order != static_cast<int32_t>(FlattenOrder::kChannelMajor)) {
    return false;
  }
  if (!activation_ok(call.attrs[attr::kFcActivation])) return false;
  const int64_t nin = int64_t{x.h} * x.w * x.c;
  if (nin > INT32_MAX) return false;
  g->batch = x.n;
  g->in_h = x.h;
  g->in_w = x.w;
  g->in_c = x.c;
  g->in_features = static_cast<int32_t>(nin);
  g->out_features = y.c;
  g->order = static_cast<FlattenOrder>(order);
  g->activation = static_cast<Activation>(call.attrs[attr::kFcActivation]);
  g->alpha = attr_float(call.attrs, attr::kFcAlphaBits);
  if (y.n != x.n || y.h != 1 || y.w != 1) return false;
  if (w.n != y.c || w.h != 1 || w.w != 1 || w.c != g->in_features) return false;
  if (b.elements() != y.c) return false;
  if (s8 && (!view_dense(call.inputs[3]) || call.inputs[3].elements() != int64_t{4} * y.c)) {
    return false;
  }
  return true;
}

}  // namespace deeptam

#endif  // DEEPTAM_LIB_KERNELS_PARAMS_FC_H_
