// Integer schemes of softmax_s8 and soft_argmin_s8 (normative; docs/quantization.md). Static
// inline only.
//
// Both take, as their LAST input, an s32 exp table [256] computed offline by quant/ from the
// input scale s_in:  T[d] = round_half_up(2^16 * exp(-s_in * d)), d = 0..255, so T[0] = 65536.
// (The runtime never evaluates exp or derives anything from float scales.)
//
// softmax_s8 (over the channel axis, K channels): for each pixel
//   d_k = q_max - q_k            (0..255)
//   S   = sum_k T[d_k]           (int32 exact; K <= kSoftmaxMaxChannels keeps 2*S < 2^31)
//   v_k = (512 * T[d_k] + S) / (2 * S)        integer division of non-negatives: round half up
//                                              of 256 * T[d_k] / S, in [0, 256]
//   out_k = min(v_k - 128, 127)               output scale 1/256, zero point -128
//
// soft_argmin_s8 (out = m * sum_l softmax(-L)_l * labels[l]), f32 output: for each pixel
//   d_l = q_l - q_min, e_l = T[d_l], S = sum_l e_l (int32 exact)
//   num = sum over l = 0..K-1 in this order of (double)e_l * (double)labels[l], in double
//         (each product is exact: 17 x 24 bits, so fused and unfused multiply-add agree)
//   out = (float)(num / (double)S), then out = out * m (float) when the multiplier is present.
#ifndef DEEPTAM_LIB_KERNELS_PARAMS_SOFTMAX_H_
#define DEEPTAM_LIB_KERNELS_PARAMS_SOFTMAX_H_

#include <cstdint>

namespace deeptam {

constexpr int32_t kSoftmaxExpBits = 16;
constexpr int32_t kSoftmaxExpOne = int32_t{1} << kSoftmaxExpBits;  // T[0]
constexpr int32_t kSoftmaxTableSize = 256;
constexpr int32_t kSoftmaxMaxChannels = 4096;  // 2 * 4096 * 2^16 = 2^29 < 2^31
constexpr float kSoftmaxOutputScale = 1.0f / 256.0f;
constexpr int32_t kSoftmaxOutputZeroPoint = -128;

/// True for a well-formed exp table: T[0] = 2^16 and 0 <= T[d] <= 2^16.
static inline bool softmax_exp_table_ok(const int32_t* table) {
  if (table[0] != kSoftmaxExpOne) return false;
  for (int32_t d = 1; d < kSoftmaxTableSize; ++d) {
    if (table[d] < 0 || table[d] > kSoftmaxExpOne) return false;
  }
  return true;
}

/// The s8 softmax output of one channel given its table entry and the pixel's sum.
static inline int8_t softmax_s8_output(int32_t e, int32_t sum) {
  const int32_t v = (512 * e + sum) / (2 * sum);
  const int32_t q = v - 128;
  return static_cast<int8_t>(q > 127 ? 127 : q);
}

}  // namespace deeptam

#endif  // DEEPTAM_LIB_KERNELS_PARAMS_SOFTMAX_H_
