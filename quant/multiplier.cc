#include "quant/multiplier.h"

#include <cmath>

namespace deeptam {
namespace quant {

Status quantize_multiplier(double real, int32_t* mult, int32_t* shift) {
  if (!(real >= 0.0) || !std::isfinite(real)) return Status::kInvalidArgument;
  *mult = 0;
  *shift = 0;
  if (real == 0.0) return Status::kOk;
  int e = 0;
  const double f = std::frexp(real, &e);  // real = f * 2^e, f in [0.5, 1)
  int64_t m = std::llround(f * 2147483648.0);
  if (m == (int64_t{1} << 31)) {
    m >>= 1;
    ++e;
  }
  if (e > kRequantMaxShift) return Status::kInvalidArgument;
  if (e < kRequantMinShift) return Status::kOk;  // |acc * real| < 2^31 * 2^-32: always rounds to 0
  *mult = static_cast<int32_t>(m);
  *shift = e;
  return Status::kOk;
}

Status requant_channel(double m, double alpha, RequantChannel* out) {
  DEEPTAM_RETURN_IF_ERROR(quantize_multiplier(m, &out->mult_pos, &out->shift_pos));
  DEEPTAM_RETURN_IF_ERROR(quantize_multiplier(m * alpha, &out->mult_neg, &out->shift_neg));
  return Status::kOk;
}

}  // namespace quant
}  // namespace deeptam
