// The operators of DeepTAM graphs: their numbers and names, and the indices of their integer
// attributes. Each op's semantics are documented in its op file, lib/ops/<name>.cc.
#ifndef DEEPTAM_OPS_H_
#define DEEPTAM_OPS_H_

#include <cstdint>

namespace deeptam {

/// The registration list of the ops: one line per op, X(enumerator, number stored in .dtq
/// files, name). Everything the library knows of op `name` (its inputs, attributes and dtypes,
/// validation, statistics and reference kernels) is in its op file lib/ops/<name>.cc.
/// Numbers are stored in .dtq files: never renumber, only append (consecutive numbers).
// clang-format off: one line per op. The closing comment keeps an appended op a one-line diff.
#define DEEPTAM_OPS(X)                 \
  X(kConv2d, 1, conv2d)                \
  X(kTConv2d, 2, tconv2d)              \
  X(kFullyConnected, 3, fc)            \
  X(kAdd, 4, add)                      \
  X(kConcat, 5, concat)                \
  X(kCrop, 6, crop)                    \
  X(kResizeNearest, 7, resize_nearest) \
  X(kAbsTanh, 8, abs_tanh)             \
  X(kSoftmax, 9, softmax)              \
  X(kSoftArgmin, 10, soft_argmin)      \
  X(kQuantize, 11, quantize)           \
  X(kDequantize, 12, dequantize)       \
  X(kReshape, 13, reshape)             \
  /* new ops: append above this line */
// clang-format on

#define DEEPTAM_OP_ENUMERATOR(e, number, name) e = (number),
enum class OpType : uint16_t {
  kInvalid = 0,
  DEEPTAM_OPS(DEEPTAM_OP_ENUMERATOR) kCount  ///< one past the last op (the numbers are consecutive)
};
#undef DEEPTAM_OP_ENUMERATOR

enum class Activation : int32_t {
  kNone = 0,
  kLeakyRelu =
      1,  ///< max(alpha*x, x); alpha in kAlphaBits (f32), or the negative requant pair (s8)
  kRelu = 2,
};

/// Indices into an op's attribute words.
namespace attr {
constexpr int kStrideH = 0, kStrideW = 1, kPadTop = 2, kPadBottom = 3, kPadLeft = 4, kPadRight = 5,
              kActivation = 6, kAlphaBits = 7;                         // conv2d, tconv2d
constexpr int kFlattenOrder = 0, kFcActivation = 1, kFcAlphaBits = 2;  // fully connected
constexpr int kAxis = 0;                                               // concat, softmax
constexpr int kOffsetY = 0, kOffsetX = 1;                              // crop
constexpr int kFactorY = 0, kFactorX = 1;                              // resize_nearest
}  // namespace attr

/// kFlattenOrder values: how an NHWC input is flattened into the dense layer's vector.
enum class FlattenOrder : int32_t {
  kNhwc = 0,         ///< memory order of the view
  kChannelMajor = 1  ///< x[c*H*W + h*W + w] as TF NCHW flatten (DeepTAM motion_fc1)
};

constexpr int kMaxOpInputs = 8;
constexpr int kMaxOpOutputs = 2;
constexpr int kMaxOpAttrs = 16;

/// The op's name from DEEPTAM_OPS ("conv2d", "fc", ...); "invalid" for any other value.
const char* op_type_name(OpType t);

/// True for ops whose inputs 1 and 2 are constant weights and bias (conv2d, tconv2d, fc): the
/// ops that carry parameters and multiply-accumulates.
bool op_has_weights(OpType t);

}  // namespace deeptam

#endif  // DEEPTAM_OPS_H_
