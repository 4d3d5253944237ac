// The normative requantization rule (lib/kernels/requant.h) on hand-computed cases, and against
// an independent 128-bit floor-division model on random and extreme inputs.
#include "lib/kernels/requant.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <limits>

#include "support/kernel_test_util.h"
#include "support/naive_conv.h"
#include "support/quant_helpers.h"

namespace deeptam {
namespace {

constexpr int32_t kHalf = 1 << 30;  // mult 2^30 with shift 0 is M = 0.5
constexpr int32_t kMaxMult = std::numeric_limits<int32_t>::max();
constexpr int32_t kI32Min = std::numeric_limits<int32_t>::min();
constexpr int32_t kI32Max = std::numeric_limits<int32_t>::max();

TEST(RequantTest, TiesRoundHalfTowardPlusInfinity) {
  EXPECT_EQ(requant_round(5, kHalf, 0), 3);    // 2.5 -> 3
  EXPECT_EQ(requant_round(-5, kHalf, 0), -2);  // -2.5 -> -2
  EXPECT_EQ(requant_round(3, kHalf, 0), 2);    // 1.5 -> 2
  EXPECT_EQ(requant_round(-3, kHalf, 0), -1);  // -1.5 -> -1
  EXPECT_EQ(requant_round(1, kHalf, 0), 1);    // 0.5 -> 1
  EXPECT_EQ(requant_round(-1, kHalf, 0), 0);   // -0.5 -> 0
  // M = 0.25: 6 * 0.25 = 1.5 -> 2, -6 * 0.25 = -1.5 -> -1, -7 * 0.25 = -1.75 -> -2.
  EXPECT_EQ(requant_round(6, kHalf, -1), 2);
  EXPECT_EQ(requant_round(-6, kHalf, -1), -1);
  EXPECT_EQ(requant_round(-7, kHalf, -1), -2);
  EXPECT_EQ(requant_round(-5, kHalf, -1), -1);  // -1.25 -> -1
}

TEST(RequantTest, NegativeValuesAndNonTies) {
  // M = 0.75 (mult 3 * 2^29, shift 0).
  const int32_t m75 = 3 << 29;
  EXPECT_EQ(requant_round(10, m75, 0), 8);     // 7.5 -> 8
  EXPECT_EQ(requant_round(-10, m75, 0), -7);   // -7.5 -> -7
  EXPECT_EQ(requant_round(-11, m75, 0), -8);   // -8.25 -> -8
  EXPECT_EQ(requant_round(-9, m75, 0), -7);    // -6.75 -> -7
  EXPECT_EQ(requant_round(100, m75, 2), 300);  // M = 3
  EXPECT_EQ(requant_round(-100, m75, 2), -300);
}

TEST(RequantTest, ShiftRangeEnds) {
  // shift 30: M = mult * 2^-1; shift -31: M = mult * 2^-62.
  EXPECT_EQ(requant_round(1, kHalf, 30), int64_t{1} << 29);
  EXPECT_EQ(requant_round(-1, kHalf, 30), -(int64_t{1} << 29));
  EXPECT_EQ(requant_round(3, 1 << 30, 30), int64_t{3} << 29);
  EXPECT_EQ(requant_round(kI32Max, kMaxMult, -31), 1);    // (2^31-1)^2 / 2^62 ~ 0.99999 -> 1
  EXPECT_EQ(requant_round(kI32Min, kMaxMult, -31), -1);   // -(2^31 (2^31-1)) / 2^62 ~ -0.5 - tiny
  EXPECT_EQ(requant_round(kI32Min, kHalf, -31), 0);       // -2^61 / 2^62 = -0.5 -> 0
  EXPECT_EQ(requant_round(kI32Max, kHalf, -31), 0);       // just below 0.5 -> 0
  EXPECT_EQ(requant_round(kI32Min + 0, kHalf, -30), -1);  // -1 exactly
}

TEST(RequantTest, Int32Extremes) {
  // shift 30 (total 1): acc * mult / 2, exact for even products.
  EXPECT_EQ(requant_round(kI32Min, kMaxMult, 30), -(int64_t{1} << 30) * int64_t{kMaxMult});
  EXPECT_EQ(requant_round(kI32Max, kMaxMult, 30),
            (int64_t{kI32Max} * kMaxMult + 1) / 2);                 // odd product: x.5 rounds up
  EXPECT_EQ(requant_round(kI32Max, kHalf, 0), (int64_t{1} << 30));  // 1073741823.5 -> 2^30
  EXPECT_EQ(requant_round(kI32Min, kHalf, 0), -(int64_t{1} << 30));
}

TEST(RequantTest, SaturationAndClamp) {
  EXPECT_EQ(requant_s8(1000, kHalf, 0, 0, -128, 127), 127);
  EXPECT_EQ(requant_s8(-1000, kHalf, 0, 0, -128, 127), -128);
  EXPECT_EQ(requant_s8(kI32Max, kMaxMult, 30, 127, -128, 127), 127);
  EXPECT_EQ(requant_s8(kI32Min, kMaxMult, 30, -128, -128, 127), -128);
  EXPECT_EQ(requant_s8(10, kHalf, 0, 120, -128, 127), 125);
  EXPECT_EQ(requant_s8(20, kHalf, 0, 120, -128, 127), 127);
  EXPECT_EQ(requant_s8(-20, kHalf, 0, -120, -128, 127), -128);
  // ReLU clamp at zp_out.
  EXPECT_EQ(requant_s8(-20, kHalf, 0, -5, -5, 127), -5);
  EXPECT_EQ(requant_s8(20, kHalf, 0, -5, -5, 127), 5);
}

TEST(RequantTest, DeadChannelGivesZeroPoint) {
  for (int32_t shift : {-31, -5, 0, 30}) {
    for (int32_t acc : {kI32Min, -1, 0, 1, kI32Max}) {
      EXPECT_EQ(requant_round(acc, 0, shift), 0);
      EXPECT_EQ(requant_s8(acc, 0, shift, 17, -128, 127), 17);
    }
  }
  EXPECT_TRUE(requant_valid(0, 0));
}

TEST(RequantTest, ActivationPairBySign) {
  // Leaky: positive M = 0.5, negative M = 0.05 (0.1 * 0.5).
  int32_t mn = 0, sn = 0;
  ASSERT_TRUE(test::quantize_multiplier(0.05, &mn, &sn));
  const RequantChannel rc{kHalf, 0, mn, sn};
  EXPECT_EQ(requant_s8_act(100, rc, 0, -128, 127), 50);
  EXPECT_EQ(requant_s8_act(-100, rc, 0, -128, 127), -5);
  EXPECT_EQ(requant_s8_act(-110, rc, 0, -128, 127), -5);  // -5.5 -> -5
  EXPECT_EQ(requant_s8_act(0, rc, 3, -128, 127), 3);
}

TEST(RequantTest, ValidRange) {
  EXPECT_TRUE(requant_valid(1 << 30, -31));
  EXPECT_TRUE(requant_valid(kMaxMult, 30));
  EXPECT_FALSE(requant_valid((1 << 30) - 1, 0));
  EXPECT_FALSE(requant_valid(-5, 0));
  EXPECT_FALSE(requant_valid(1 << 30, 31));
  EXPECT_FALSE(requant_valid(1 << 30, -32));
}

TEST(RequantTest, QuantizeMultiplierHelper) {
  int32_t m = 0, s = 0;
  ASSERT_TRUE(test::quantize_multiplier(0.5, &m, &s));
  EXPECT_EQ(m, 1 << 30);
  EXPECT_EQ(s, 0);
  ASSERT_TRUE(test::quantize_multiplier(1.0, &m, &s));
  EXPECT_EQ(m, 1 << 30);
  EXPECT_EQ(s, 1);
  ASSERT_TRUE(test::quantize_multiplier(std::ldexp(1.0, -32), &m, &s));
  EXPECT_EQ(m, 1 << 30);
  EXPECT_EQ(s, -31);
  ASSERT_TRUE(test::quantize_multiplier(std::ldexp(1.0, -40), &m, &s));
  EXPECT_EQ(m, 0);  // below the range: dead
  EXPECT_FALSE(test::quantize_multiplier(std::ldexp(1.0, 31), &m, &s));
  ASSERT_TRUE(test::quantize_multiplier(0.1, &m, &s));
  EXPECT_TRUE(requant_valid(m, s));
  EXPECT_NEAR(test::multiplier_value(m, s), 0.1, 1e-10);
  ASSERT_TRUE(test::quantize_multiplier(0.999999999999, &m, &s));  // rounds up to 2^31
  EXPECT_TRUE(requant_valid(m, s));
  EXPECT_EQ(m, 1 << 30);
  EXPECT_EQ(s, 1);
}

TEST(RequantTest, MatchesIndependentModel) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const std::vector<int32_t> special_acc = {kI32Min, kI32Min + 1, -65536, -3, -2, -1, 0, 1, 2, 3,
                                            65535,   kI32Max - 1, kI32Max};
  for (int i = 0; i < test::iterations(200000); ++i) {
    const int32_t acc = rng.chance(0.2) ? rng.pick(special_acc)
                                        : static_cast<int32_t>(rng.uniform64(kI32Min, kI32Max));
    const int32_t mult = rng.chance(0.1) ? rng.pick(std::vector<int32_t>{1 << 30, kMaxMult, 0})
                                         : rng.uniform(1 << 30, kMaxMult);
    const int32_t shift =
        rng.chance(0.2) ? rng.pick(std::vector<int32_t>{-31, 30, 0}) : rng.uniform(-31, 30);
    const int32_t zp =
        rng.chance(0.2) ? rng.pick(std::vector<int32_t>{-128, 127}) : rng.uniform(-128, 127);
    ASSERT_EQ(requant_round(acc, mult, shift), test::naive_round(acc, mult, shift))
        << acc << " " << mult << " " << shift;
    ASSERT_EQ(int32_t{requant_s8(acc, mult, shift, zp, -128, 127)},
              test::naive_requant(acc, mult, shift, zp, -128, 127));
  }
}

}  // namespace
}  // namespace deeptam
