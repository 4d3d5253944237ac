// host/synthetic/portable_math.h: accuracy against glibc on random arguments, and the same bits
// on every target (a hash of a million results pinned here; the aarch64 CI stage runs this test
// under qemu, where glibc's own acosf disagrees with x86-64's on 1.4 % of [0.5, 1]).
#include "host/synthetic/portable_math.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>

#include <gtest/gtest.h>

namespace deeptam {
namespace {

double ulps(double got, double want) {
  const double ulp = std::fabs(std::nextafter(want, INFINITY) - want);
  return std::fabs(got - want) / ulp;
}

TEST(PortableMath, WithinEightUlpOfLibm) {
  std::mt19937_64 g(7);
  std::uniform_real_distribution<double> u(-1, 1);
  double worst_acos = 0, worst_atan2 = 0;
  for (int i = 0; i < 200000; ++i) {
    const double x = u(g);
    worst_acos = std::max(worst_acos, ulps(portable::acos(x), std::acos(x)));
    const double y = u(g) * 5, z = u(g) * 3;
    worst_atan2 = std::max(worst_atan2, ulps(portable::atan2(y, z), std::atan2(y, z)));
  }
  EXPECT_LE(worst_acos, 8.0);
  EXPECT_LE(worst_atan2, 8.0);
}

TEST(PortableMath, FloatAcosIsTheRoundedDouble) {
  std::mt19937 g(3);
  std::uniform_real_distribution<float> u(-1, 1);
  for (int i = 0; i < 100000; ++i) {
    const float x = u(g);
    EXPECT_EQ(portable::acos(x), static_cast<float>(portable::acos(static_cast<double>(x))));
    const float want = std::acos(x);  // glibc acosf: within one float ulp
    EXPECT_LE(std::fabs(portable::acos(x) - want), std::nextafter(want, 4.0f) - want) << x;
  }
}

TEST(PortableMath, EdgesAndQuadrants) {
  EXPECT_EQ(portable::acos(1.0), 0.0);
  EXPECT_DOUBLE_EQ(portable::acos(-1.0), portable::kPi);
  EXPECT_DOUBLE_EQ(portable::acos(0.0), portable::kHalfPi);
  EXPECT_TRUE(std::isnan(portable::acos(1.0000001)));
  EXPECT_TRUE(std::isnan(portable::acos(std::nan(""))));
  EXPECT_TRUE(std::isnan(portable::atan2(std::nan(""), 1.0)));
  EXPECT_EQ(portable::atan2(0.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(portable::atan2(0.0, -1.0), portable::kPi);
  EXPECT_DOUBLE_EQ(portable::atan2(-0.0, -1.0), -portable::kPi);
  EXPECT_DOUBLE_EQ(portable::atan2(1.0, 0.0), portable::kHalfPi);
  EXPECT_DOUBLE_EQ(portable::atan2(-1.0, 0.0), -portable::kHalfPi);
  for (double a = -3.1; a < 3.1; a += 0.05) {
    EXPECT_NEAR(portable::atan2(std::sin(a), std::cos(a)), a, 1e-15) << a;
  }
  EXPECT_EQ(portable::hypot(3.0, 4.0), 5.0);
}

uint64_t fnv1a(uint64_t h, const void* p, size_t n) {
  const auto* b = static_cast<const unsigned char*>(p);
  for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 0x100000001B3ull;
  return h;
}

// The same bits everywhere: a fixed argument sequence (integer arithmetic, no libm) through each
// function. The constant was printed on x86-64 and must hold under qemu-aarch64 and armhf.
TEST(PortableMath, SameBitsOnEveryTarget) {
  uint64_t h = 0xCBF29CE484222325ull;
  uint32_t s = 12345;
  for (int i = 0; i < 1000000; ++i) {
    s = s * 1664525u + 1013904223u;
    const double x = static_cast<double>(static_cast<int32_t>(s)) / 2147483648.0;  // [-1, 1)
    const double r[3] = {portable::acos(x), portable::atan2(x, 0.5 - x), portable::hypot(x, 1 - x)};
    const float f = portable::acos(static_cast<float>(x));
    h = fnv1a(h, r, sizeof(r));
    h = fnv1a(h, &f, sizeof(f));
  }
  std::printf("portable math hash 0x%016llx\n", static_cast<unsigned long long>(h));
  EXPECT_EQ(h, 0xade54fe5689f0857ull);
}

}  // namespace
}  // namespace deeptam
