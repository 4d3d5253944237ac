// Integer scheme of add_s8 (normative; docs/quantization.md derives it). Static inline only.
//
// Inputs: summands q_0 .. q_{n-1} (s8, per tensor, equal shapes, n in 2..4), then an s32 table
// [n + 1, 2] of (mult, shift) rows. For every element:
//   t_i = requant_round((q_i - zp_i) * 2^kAddLeftShift, mult_i, shift_i)      (int32, exact)
//   S   = t_0 + ... + t_{n-1}                                                 (int32, exact)
//   out = requant_s8(S, mult_n, shift_n, zp_out, -128, 127)
// with real multipliers (quant/ stores them as mult * 2^(shift - 31), double precision):
//   M_i = s_i / (2^kAddLeftShift * s_acc),  M_n = s_acc / s_out,
// for a common sum scale s_acc; the recommended choice is s_acc = 2 * max_i(s_i) / 2^20, i.e.
//   M_i = s_i / (2 * max_j s_j)  (<= 1/2),   M_n = 2 * max_j s_j / (2^20 * s_out).
// Constraint checked by supports(): summand shifts <= 0 (M_i < 1), so |t_i| <= 255 * 2^20 < 2^28
// and the sum of at most 4 terms stays below 2^30: no saturation step exists anywhere.
#ifndef DEEPTAM_LIB_KERNELS_PARAMS_ADD_H_
#define DEEPTAM_LIB_KERNELS_PARAMS_ADD_H_

#include <cstdint>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/requant.h"

namespace deeptam {

constexpr int32_t kAddLeftShift = 20;
constexpr int32_t kAddMinSummands = 2;
constexpr int32_t kAddMaxSummands = 4;

/// One summand's contribution to the common int32 sum.
static constexpr int32_t add_s8_term(int32_t q, int32_t zp, int32_t mult, int32_t shift) {
  return static_cast<int32_t>(requant_round((q - zp) * (int32_t{1} << kAddLeftShift), mult, shift));
}

/// True when the table rows hold valid multipliers and every summand row has shift <= 0.
static inline bool add_s8_table_ok(const int32_t* table, int32_t num_summands) {
  for (int32_t i = 0; i <= num_summands; ++i) {
    const int32_t mult = table[2 * i], shift = table[2 * i + 1];
    if (!requant_valid(mult, shift)) return false;
    if (i < num_summands && shift > 0) return false;
  }
  return true;
}

}  // namespace deeptam

#endif  // DEEPTAM_LIB_KERNELS_PARAMS_ADD_H_
