// Host-side quantization helpers for tests (double precision, as quant/ computes them offline).
#ifndef DEEPTAM_TESTS_SUPPORT_QUANT_HELPERS_H_
#define DEEPTAM_TESTS_SUPPORT_QUANT_HELPERS_H_

#include <cstdint>
#include <vector>

namespace deeptam {
namespace test {

/// Splits real >= 0 into mult * 2^(shift - 31) with mult in [2^30, 2^31) and shift in [-31, 30]
/// (lib/kernels/requant.h). real == 0, or a real too small for shift -31 (below 2^-32 after
/// rounding), gives the dead channel (mult 0, shift 0). Returns false (and mult 0) when real is
/// negative, not finite, or too large (>= 2^30).
bool quantize_multiplier(double real, int32_t* mult, int32_t* shift);

/// The real multiplier mult * 2^(shift - 31) (exact in double).
double multiplier_value(int32_t mult, int32_t shift);

/// s32 exp table of softmax_s8 / soft_argmin_s8: T[d] = round_half_up(2^16 exp(-scale * d)).
std::vector<int32_t> softmax_exp_table(double input_scale);

/// s8 lookup table of abs_tanh_s8: lut[q + 128] = clamp(zp_out + round(|tanh(s_in (q - zp_in))|
/// / s_out)), ties away from zero.
std::vector<int8_t> abs_tanh_table(double s_in, int32_t zp_in, double s_out, int32_t zp_out);

}  // namespace test
}  // namespace deeptam

#endif  // DEEPTAM_TESTS_SUPPORT_QUANT_HELPERS_H_
