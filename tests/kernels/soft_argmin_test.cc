// soft_argmin reference kernels: s8 bit-exact against the documented scheme (exact integer
// weights, double numerator in label order), within a stated bound of the exact value; f32
// against double.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "deeptam/ops.h"
#include "lib/kernels/reference_kernels.h"
#include "support/kernel_test_util.h"
#include "support/quant_helpers.h"

namespace deeptam {
namespace {

TEST(SoftArgminTest, S8MatchesScheme) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kSoftArgmin, KernelDomain::kS8);
  EXPECT_STREQ(k.name, "soft_argmin_s8_reference");
  for (int it = 0; it < test::iterations(200); ++it) {
    SCOPED_TRACE(it);
    const int n = rng.chance(0.2) ? 2 : 1, h = rng.size(9), w = rng.size(9);
    const int kc = rng.pick(std::vector<int>{1, 2, 8, 16, 31, 32, 33});
    const bool with_m = rng.chance(0.5);
    const float s_in = static_cast<float>(rng.real(0.005, 0.2));
    const int32_t zp = rng.pick(std::vector<int32_t>{-128, 127, rng.uniform(-128, 127)});
    test::HostTensor cost(DType::kS8, n, h, w, kc, kc + (rng.chance(0.3) ? 3 : 0));
    cost.set_quant(s_in, zp);
    test::HostTensor labels(DType::kF32, 1, 1, 1, kc), table(DType::kS32, 1, 1, 1, 256);
    test::HostTensor m(DType::kF32, n, h, w, 1, rng.chance(0.3) ? 2 : 1);
    test::HostTensor y(DType::kF32, n, h, w, 1, rng.chance(0.3) ? 4 : 1);
    std::vector<float> lab(static_cast<size_t>(kc));
    for (int l = 0; l < kc; ++l)
      lab[size_t(l)] = 0.01f + 2.49f * float(l) / float(std::max(1, kc - 1));
    labels.assign(lab);
    const std::vector<int32_t> t = test::softmax_exp_table(double(s_in));
    table.assign(t);
    const int mode = rng.uniform(0, 4);
    for (int64_t e = 0; e < cost.view().elements(); ++e) {
      cost.flat<int8_t>(e) =
          static_cast<int8_t>(mode == 0 ? -128 : (mode == 1 ? 127 : rng.uniform(-128, 127)));
    }
    for (int64_t e = 0; e < m.view().elements(); ++e) m.flat<float>(e) = float(rng.real(0.1, 3.0));
    test::CallBuilder cb;
    cb.in(cost).in(labels);
    if (with_m) cb.in(m);
    cb.in(table).out(y);
    std::vector<TensorView> pi, po;
    ASSERT_TRUE(k.supports(cb.plan_call(&pi, &po, {1})));
    ASSERT_EQ(k.run(cb.call()), Status::kOk);
    for (int b = 0; b < n; ++b) {
      for (int yy = 0; yy < h; ++yy) {
        for (int xx = 0; xx < w; ++xx) {
          int32_t qmin = 127;
          for (int l = 0; l < kc; ++l)
            qmin = std::min<int32_t>(qmin, cost.at<int8_t>(b, yy, xx, l));
          int64_t sum = 0;
          double num = 0.0, exact_num = 0.0, exact_den = 0.0;
          for (int l = 0; l < kc; ++l) {
            const int32_t q = cost.at<int8_t>(b, yy, xx, l);
            sum += t[size_t(q - qmin)];
            num += double(t[size_t(q - qmin)]) * double(lab[size_t(l)]);
            const double p = std::exp(-double(s_in) * (q - qmin));
            exact_num += p * double(lab[size_t(l)]);
            exact_den += p;
          }
          float expected = static_cast<float>(num / double(sum));
          const float mv = m.at<float>(b, yy, xx, 0);
          if (with_m) expected *= mv;
          const float got = y.at<float>(b, yy, xx, 0);
          ASSERT_EQ(got, expected) << "pixel " << b << "," << yy << "," << xx;
          // Table rounding (<= 0.5 / 2^16 per weight, relative to T[0]) bounds the deviation
          // from the exact softmax expectation by kc * 2^-17 * 2 * max|label| (times m).
          const double exact = exact_num / exact_den * (with_m ? double(mv) : 1.0);
          const double bound =
              (kc * std::ldexp(1.0, -16) * 2.5 + 1e-6) * (with_m ? double(mv) : 1.0);
          EXPECT_NEAR(double(got), exact, bound);
        }
      }
    }
    EXPECT_TRUE(y.canaries_intact());
  }
}

TEST(SoftArgminTest, F32MatchesDoubleModel) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kSoftArgmin, KernelDomain::kF32);
  EXPECT_STREQ(k.name, "soft_argmin_f32_reference");
  for (int it = 0; it < test::iterations(100); ++it) {
    const int h = rng.size(9), w = rng.size(9), kc = rng.size(33);
    const bool with_m = rng.chance(0.5);
    test::HostTensor cost(DType::kF32, 1, h, w, kc, kc + rng.uniform(0, 2)),
        labels(DType::kF32, 1, 1, 1, kc), m(DType::kF32, 1, h, w, 1),
        y(DType::kF32, 1, h, w, 1, rng.uniform(1, 3));
    for (int64_t e = 0; e < cost.view().elements(); ++e)
      cost.flat<float>(e) = float(rng.real(0, 10));
    for (int64_t e = 0; e < kc; ++e) labels.flat<float>(e) = float(rng.real(0.01, 2.5));
    for (int64_t e = 0; e < m.view().elements(); ++e) m.flat<float>(e) = float(rng.real(0.1, 3));
    test::CallBuilder cb;
    cb.in(cost).in(labels);
    if (with_m) cb.in(m);
    cb.out(y);
    ASSERT_EQ(k.run(cb.call()), Status::kOk);
    for (int yy = 0; yy < h; ++yy) {
      for (int xx = 0; xx < w; ++xx) {
        double mn = 1e30, num = 0, den = 0;
        for (int l = 0; l < kc; ++l) mn = std::min(mn, double(cost.at<float>(0, yy, xx, l)));
        for (int l = 0; l < kc; ++l) {
          const double p = std::exp(mn - double(cost.at<float>(0, yy, xx, l)));
          num += p * double(labels.flat<float>(l));
          den += p;
        }
        const double ref = num / den * (with_m ? double(m.at<float>(0, yy, xx, 0)) : 1.0);
        ASSERT_NEAR(double(y.at<float>(0, yy, xx, 0)), ref, 1e-5 * std::fabs(ref) + 1e-6);
      }
    }
    EXPECT_TRUE(y.canaries_intact());
  }
}

}  // namespace
}  // namespace deeptam
