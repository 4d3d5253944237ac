// The operators of DeepTAM graphs, their inputs and their integer attributes.
// Numbers are stored in .dtq files: never renumber, only append.
#ifndef DEEPTAM_OPS_H_
#define DEEPTAM_OPS_H_

#include <cstdint>

namespace deeptam {

enum class OpType : uint16_t {
  kInvalid = 0,
  /// inputs: x, weights OHWI, bias [Cout], (s8 only) requant s32 [Cout, 4]
  /// attrs: kStrideH, kStrideW, kPadTop, kPadBottom, kPadLeft, kPadRight, kActivation, kAlphaBits.
  /// x may be s8 or u8 with per-channel zero points (network inputs); padded taps take the
  /// input zero point of their channel, so they contribute nothing.
  kConv2d = 1,
  /// Transposed conv (scatter form) y[o, sh*i + u - pad_top, sw*j + v - pad_left] += W[o,u,v,c] x[c,i,j];
  /// contributions outside the output tensor are dropped (TF SAME k4 s2: pad_top = pad_left = 1).
  /// inputs and attrs as kConv2d (kPadBottom/kPadRight unused, must be 0).
  kTConv2d = 2,
  /// inputs: x (any NHWC shape), weights [Nout, 1, 1, Nin], bias, (s8) requant [Nout, 4].
  /// attrs: kFlattenOrder, kActivation, kAlphaBits. Output [N, 1, 1, Nout].
  kFullyConnected = 3,
  /// Element-wise sum of 2..4 equally shaped inputs, no activation.
  /// s8: last input is an s32 table [num_summands + 1, 2] of (mult, shift): one row per summand
  /// (rescale to the common sum scale) and a last row for the output (lib/kernels/add docs).
  kAdd = 4,
  /// Channel concat of 2..8 inputs with equal N, H, W. Zero-copy when the planner can alias.
  kConcat = 5,
  /// Top-left crop: output shape <= input shape; attrs kOffsetY, kOffsetX (0 in DeepTAM).
  kCrop = 6,
  /// Decimation out[y, x] = in[fy*y, fx*x] (TF 1.4 resize_nearest, align_corners=false, halving).
  /// attrs: kFactorY, kFactorX.
  kResizeNearest = 7,
  /// y = |tanh(x)| (fixed-band output). s8: input 1 is an s8 lookup table [256] indexed by q + 128.
  kAbsTanh = 8,
  /// Softmax over the channel (label) axis. s8 output scale 1/256, zero point -128; the s8 form
  /// takes a second input, the s32 exp table [256] (docs/quantization.md).
  kSoftmax = 9,
  /// out = m * sum_l softmax(-L)_l * labels[l] over the channel axis of L.
  /// inputs: L [N,H,W,K], labels f32 [K] (constant), optional per-pixel multiplier m [N,H,W,1],
  /// and for s8 L a last input, the s32 exp table [256].
  kSoftArgmin = 10,
  /// f32 (or u8/s8 with other params) -> s8 with the output tensor's params.
  kQuantize = 11,
  /// s8 -> f32.
  kDequantize = 12,
  /// Same bytes, new shape (contiguous tensors only). Resolved as a view by the planner.
  kReshape = 13,
  kCount
};

enum class Activation : int32_t {
  kNone = 0,
  kLeakyRelu = 1,  ///< max(alpha*x, x); alpha in kAlphaBits (f32), or the negative requant pair (s8)
  kRelu = 2,
};

/// Indices into an op's attribute words.
namespace attr {
constexpr int kStrideH = 0, kStrideW = 1, kPadTop = 2, kPadBottom = 3, kPadLeft = 4,
              kPadRight = 5, kActivation = 6, kAlphaBits = 7;  // conv2d, tconv2d
constexpr int kFlattenOrder = 0, kFcActivation = 1, kFcAlphaBits = 2;  // fully connected
constexpr int kAxis = 0;                                              // concat, softmax
constexpr int kOffsetY = 0, kOffsetX = 1;                             // crop
constexpr int kFactorY = 0, kFactorX = 1;                             // resize_nearest
}  // namespace attr

/// kFlattenOrder values: how an NHWC input is flattened into the dense layer's vector.
enum class FlattenOrder : int32_t {
  kNhwc = 0,         ///< memory order of the view
  kChannelMajor = 1  ///< x[c*H*W + h*W + w] as TF NCHW flatten (DeepTAM motion_fc1)
};

constexpr int kMaxOpInputs = 8;
constexpr int kMaxOpOutputs = 2;
constexpr int kMaxOpAttrs = 16;

const char* op_type_name(OpType t);

}  // namespace deeptam

#endif  // DEEPTAM_OPS_H_
