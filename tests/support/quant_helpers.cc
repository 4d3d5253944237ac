#include "support/quant_helpers.h"

#include <cmath>

namespace deeptam {
namespace test {

bool quantize_multiplier(double real, int32_t* mult, int32_t* shift) {
  *mult = 0;
  *shift = 0;
  if (!(real >= 0.0) || !std::isfinite(real)) return false;
  if (real == 0.0) return true;
  int exponent = 0;
  const double fraction = std::frexp(real, &exponent);  // real = fraction * 2^exponent
  int64_t m = static_cast<int64_t>(std::llround(std::ldexp(fraction, 31)));
  if (m == (int64_t{1} << 31)) {
    m >>= 1;
    ++exponent;
  }
  if (exponent > 30) return false;
  if (exponent < -31) {
    // Too small for the stored range: the channel is dead (its outputs are zp_out).
    return true;
  }
  *mult = static_cast<int32_t>(m);
  *shift = exponent;
  return true;
}

double multiplier_value(int32_t mult, int32_t shift) {
  return std::ldexp(static_cast<double>(mult), shift - 31);
}

std::vector<int32_t> softmax_exp_table(double input_scale) {
  std::vector<int32_t> table(256);
  for (int d = 0; d < 256; ++d) {
    table[static_cast<size_t>(d)] =
        static_cast<int32_t>(std::floor(65536.0 * std::exp(-input_scale * d) + 0.5));
  }
  return table;
}

std::vector<int8_t> abs_tanh_table(double s_in, int32_t zp_in, double s_out, int32_t zp_out) {
  std::vector<int8_t> lut(256);
  for (int q = -128; q < 128; ++q) {
    const double y = std::fabs(std::tanh(s_in * (q - zp_in)));
    long v = std::lround(y / s_out) + zp_out;
    v = v < -128 ? -128 : (v > 127 ? 127 : v);
    lut[static_cast<size_t>(q + 128)] = static_cast<int8_t>(v);
  }
  return lut;
}

}  // namespace test
}  // namespace deeptam
