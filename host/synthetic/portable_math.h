// Elementary functions from IEEE-exact operations only (+, -, *, /, sqrt, ldexp, floor), so the
// result is the same bits on every target built with -ffp-contract=off. glibc's are not
// correctly rounded and some round differently on aarch64 and x86-64 (hypot: 12 % of random
// arguments, acosf: 1.4 % of the floats in [0.5, 1]). The renderer uses these so that a scene,
// its trajectory and its frames are the same bits on the board and the host. Accuracy: within 8
// ulp of glibc's double results (tests/capture/portable_math_test.cc); float versions round the
// double result. The library (lib/) keeps glibc's float functions: the normative fixtures of
// the original geometry ops (fixtures/) were computed with them.
#ifndef DEEPTAM_HOST_SYNTHETIC_PORTABLE_MATH_H_
#define DEEPTAM_HOST_SYNTHETIC_PORTABLE_MATH_H_

#include <cmath>

namespace deeptam {
namespace portable {

constexpr double kPi = 3.14159265358979311600;      // nearest double to pi
constexpr double kHalfPi = 1.57079632679489655800;  // nearest double to pi / 2

/// atan(x) for 0 <= x <= 1: three halvings, atan x = 2 atan(x / (1 + sqrt(1 + x^2))), bring x
/// under tan(pi / 32) < 0.0985, where the odd series to x^21 is below 2^-60 relative.
inline double atan_unit(double x) {
  for (int i = 0; i < 3; ++i) x = x / (1.0 + std::sqrt(1.0 + x * x));
  const double z = x * x;
  double p = 1.0 / 21;
  p = 1.0 / 19 - z * p;
  p = 1.0 / 17 - z * p;
  p = 1.0 / 15 - z * p;
  p = 1.0 / 13 - z * p;
  p = 1.0 / 11 - z * p;
  p = 1.0 / 9 - z * p;
  p = 1.0 / 7 - z * p;
  p = 1.0 / 5 - z * p;
  p = 1.0 / 3 - z * p;
  p = 1.0 - z * p;
  return 8.0 * (x * p);
}

/// atan2(y, x) for finite arguments (NaN in, NaN out); atan2(0, 0) = 0, and atan2(+-0, x < 0)
/// = +-pi.
inline double atan2(double y, double x) {
  if (std::isnan(x) || std::isnan(y)) return x + y;
  const double ax = std::fabs(x), ay = std::fabs(y);
  double t;
  if (ay <= ax) {
    t = ax > 0 ? atan_unit(ay / ax) : 0.0;
  } else {
    t = kHalfPi - atan_unit(ax / ay);
  }
  if (std::signbit(x)) t = kPi - t;
  return std::signbit(y) ? -t : t;
}

/// acos(x) for -1 <= x <= 1 (NaN outside, as std::acos).
inline double acos(double x) { return atan2(std::sqrt((1.0 - x) * (1.0 + x)), x); }
inline float acos(float x) { return static_cast<float>(acos(static_cast<double>(x))); }

/// sqrt(x^2 + y^2) without glibc's hypot (whose rounding differs between targets); no
/// protection from overflow, which the callers' metre and radian values never approach.
inline double hypot(double x, double y) { return std::sqrt(x * x + y * y); }

/// sin and cos for |x| < 2^20 (larger arguments lose accuracy, never bits across targets):
/// Cody-Waite reduction by pi/2 in three parts, Taylor polynomials on [-pi/4, pi/4].
inline void sincos(double x, double* s, double* c) {
  constexpr double kTwoOverPi = 0.63661977236758138243;
  constexpr double kP1 = 1.57079632673412561417e+00;  // pi/2 = kP1 + kP2 + kP3 (33 + 33 + 53 bits)
  constexpr double kP2 = 6.07710050630396597660e-11;
  constexpr double kP3 = 2.02226624879595063154e-21;
  const double k = std::floor(x * kTwoOverPi + 0.5);
  const double r = ((x - k * kP1) - k * kP2) - k * kP3;
  const double z = r * r;
  // sin r = r (1 - z/3! + z^2/5! - ...), cos r = 1 - z/2! + z^2/4! - ..., to r^17 / r^18.
  double ps = 1.0 / 355687428096000.0;  // 1/17!
  ps = 1.0 / 1307674368000.0 - z * ps;  // 1/15!
  ps = 1.0 / 6227020800.0 - z * ps;     // 1/13!
  ps = 1.0 / 39916800.0 - z * ps;       // 1/11!
  ps = 1.0 / 362880.0 - z * ps;         // 1/9!
  ps = 1.0 / 5040.0 - z * ps;           // 1/7!
  ps = 1.0 / 120.0 - z * ps;            // 1/5!
  ps = 1.0 / 6.0 - z * ps;              // 1/3!
  const double sr = r - r * (z * ps);
  double pc = 1.0 / 6402373705728000.0;  // 1/18!
  pc = 1.0 / 20922789888000.0 - z * pc;  // 1/16!
  pc = 1.0 / 87178291200.0 - z * pc;     // 1/14!
  pc = 1.0 / 479001600.0 - z * pc;       // 1/12!
  pc = 1.0 / 3628800.0 - z * pc;         // 1/10!
  pc = 1.0 / 40320.0 - z * pc;           // 1/8!
  pc = 1.0 / 720.0 - z * pc;             // 1/6!
  pc = 1.0 / 24.0 - z * pc;              // 1/4!
  pc = 0.5 - z * pc;                     // 1/2!
  const double cr = 1.0 - z * pc;
  const long q = static_cast<long>(k) & 3;
  *s = q == 0 ? sr : q == 1 ? cr : q == 2 ? -sr : -cr;
  *c = q == 0 ? cr : q == 1 ? -sr : q == 2 ? -cr : sr;
}
inline double sin(double x) {
  double s, c;
  sincos(x, &s, &c);
  return s;
}
inline double cos(double x) {
  double s, c;
  sincos(x, &s, &c);
  return c;
}
inline float sin(float x) { return static_cast<float>(sin(static_cast<double>(x))); }
inline float cos(float x) { return static_cast<float>(cos(static_cast<double>(x))); }

/// exp(x): x = k ln2 + r with |r| <= ln2 / 2, Taylor to r^14, times 2^k (exact); 0 below
/// -745, inf above 709.8.
inline double exp(double x) {
  if (std::isnan(x)) return x;
  if (x > 709.78) return HUGE_VAL;
  if (x < -745.2) return 0.0;
  constexpr double kLn2Hi = 6.93147180369123816490e-01;  // ln 2 = kLn2Hi + kLn2Lo
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  constexpr double kInvLn2 = 1.44269504088896338700e+00;
  const double k = std::floor(x * kInvLn2 + 0.5);
  const double r = (x - k * kLn2Hi) - k * kLn2Lo;
  double p = 1.0 / 14;
  for (int n = 13; n >= 1; --n) p = 1.0 + r * p / n;  // 1 + r/1 (1 + r/2 (1 + ... r/14))
  return std::ldexp(p, static_cast<int>(k));
}

/// log(x) for x > 0 (NaN below 0, -inf at 0): x = m 2^e with m in [sqrt 1/2, sqrt 2),
/// log m = 2 atanh(s), s = (m - 1) / (m + 1), odd series to s^23.
inline double log(double x) {
  if (std::isnan(x) || x < 0) return std::nan("");
  if (x == 0) return -HUGE_VAL;
  if (std::isinf(x)) return x;
  int e = 0;
  double m = std::frexp(x, &e);  // m in [0.5, 1)
  if (m < 0.70710678118654752440) {
    m *= 2;
    --e;
  }
  const double s = (m - 1.0) / (m + 1.0), z = s * s;
  double p = 1.0 / 23;
  for (int n = 21; n >= 1; n -= 2) p = 1.0 / n + z * p;
  constexpr double kLn2Hi = 6.93147180369123816490e-01;
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  return e * kLn2Hi + (2.0 * s * p + e * kLn2Lo);
}

}  // namespace portable
}  // namespace deeptam

#endif  // DEEPTAM_HOST_SYNTHETIC_PORTABLE_MATH_H_
