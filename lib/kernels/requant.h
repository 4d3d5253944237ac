// NORMATIVE requantization of deeptam-edge: every kernel on every ISA reproduces these functions
// bit for bit. Nothing else in the project rounds an int32 accumulator to int8.
//
// Scheme (docs/quantization.md derives it):
//   real_out = s_in * s_w[c] * acc     acc = bias[c] + sum w[c,k] * (x[k] - zp_in)
//   q_out    = zp_out + round(acc * M),   M = s_in * s_w[c] / s_out
//   M is stored offline (quant/, in double precision) as mult * 2^(shift - 31) with
//   mult in [2^30, 2^31) and shift in [-31, 30]; mult == 0 marks a dead channel (output zp_out).
//   Rounding: ONE rounding step, half toward +infinity, of the exact 64-bit product
//   (acc * mult + 2^(total-1)) >> total, total = 31 - shift in [1, 62]. No intermediate
//   rounding, no saturating doubling-high-multiply: the product is exact in int64
//   (|acc * mult| < 2^31 * 2^31 = 2^62, plus the rounding term < 2^62, fits in int63).
//   Then add zp_out and clamp to [qmin, qmax].
//   Leaky ReLU is fused: a second (mult, shift) pair, used when acc < 0, encodes alpha * M.
//   Since acc < 0 exactly when real_out < 0, this equals lrelu applied before rounding.
//
// Only static constexpr / static inline functions here (port TUs include this header).
#ifndef DEEPTAM_LIB_KERNELS_REQUANT_H_
#define DEEPTAM_LIB_KERNELS_REQUANT_H_

#include <cstdint>

namespace deeptam {

static_assert((-3 >> 1) == -2, "arithmetic right shift of negative values required");
static_assert((int64_t{-3} >> 1) == -2, "arithmetic right shift of negative values required");

constexpr int32_t kRequantMinShift = -31;
constexpr int32_t kRequantMaxShift = 30;
constexpr int32_t kRequantMinMult = 1 << 30;           // inclusive, except 0 (dead channel)
constexpr int64_t kRequantMaxMult = int64_t{1} << 31;  // exclusive

/// round(acc * mult * 2^(shift-31)), half toward +inf, as an exact int64 (no clamping).
static constexpr int64_t requant_round(int32_t acc, int32_t mult, int32_t shift) {
  const int total = 31 - shift;  // 1..62
  return (int64_t{acc} * mult + (int64_t{1} << (total - 1))) >> total;
}

/// The normative int32 -> int8 requantization.
static constexpr int8_t requant_s8(int32_t acc, int32_t mult, int32_t shift, int32_t zp_out,
                                   int32_t qmin, int32_t qmax) {
  const int64_t q = requant_round(acc, mult, shift) + zp_out;
  return static_cast<int8_t>(q < qmin ? qmin : (q > qmax ? qmax : q));
}

/// Per-output-channel requantization entry as stored in a model's requant table
/// (s32 tensor [Cout, 4]): the pair for acc >= 0 and the pair for acc < 0.
struct RequantChannel {
  int32_t mult_pos, shift_pos, mult_neg, shift_neg;
};

/// Requantization with the fused activation: picks the pair by the accumulator's sign.
static constexpr int8_t requant_s8_act(int32_t acc, const RequantChannel& rc, int32_t zp_out,
                                       int32_t qmin, int32_t qmax) {
  return acc >= 0 ? requant_s8(acc, rc.mult_pos, rc.shift_pos, zp_out, qmin, qmax)
                  : requant_s8(acc, rc.mult_neg, rc.shift_neg, zp_out, qmin, qmax);
}

/// True when (mult, shift) is a valid stored multiplier.
static constexpr bool requant_valid(int32_t mult, int32_t shift) {
  return shift >= kRequantMinShift && shift <= kRequantMaxShift &&
         (mult == 0 || (mult >= kRequantMinMult && int64_t{mult} < kRequantMaxMult));
}

}  // namespace deeptam

#endif  // DEEPTAM_LIB_KERNELS_REQUANT_H_
