// softmax reference kernels: s8 bit-exact against an independent model of the documented scheme
// (lib/kernels/params/softmax.h) and within one output step of the exact softmax; f32 against
// double.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "deeptam/ops.h"
#include "lib/kernels/reference_kernels.h"
#include "support/kernel_test_util.h"
#include "support/quant_helpers.h"

namespace deeptam {
namespace {

TEST(SoftmaxTest, S8MatchesExactModel) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kSoftmax, KernelDomain::kS8);
  EXPECT_STREQ(k.name, "softmax_s8_reference");
  for (int it = 0; it < test::iterations(300); ++it) {
    SCOPED_TRACE(it);
    const int h = rng.size(9), w = rng.size(9);
    const int kc = rng.pick(std::vector<int>{1, 2, 3, 5, 7, 8, 9, 16, 31, 32, 33, 64, 257});
    const double s_in = rng.pick(std::vector<double>{1e-4, 0.01, 0.05, rng.real(0.001, 0.5), 2.0});
    const int32_t zp = rng.pick(std::vector<int32_t>{-128, 127, rng.uniform(-128, 127)});
    test::HostTensor x(DType::kS8, 1, h, w, kc, kc + (rng.chance(0.3) ? 2 : 0));
    test::HostTensor y(DType::kS8, 1, h, w, kc, kc + (rng.chance(0.3) ? 1 : 0));
    test::HostTensor table(DType::kS32, 1, 1, 1, 256);
    x.set_quant(float(s_in), zp);
    y.set_quant(1.0f / 256.0f, -128);
    const std::vector<int32_t> t = test::softmax_exp_table(double(float(s_in)));
    table.assign(t);
    const int mode = rng.uniform(0, 4);
    for (int64_t e = 0; e < x.view().elements(); ++e) {
      x.flat<int8_t>(e) =
          static_cast<int8_t>(mode == 0 ? -128 : (mode == 1 ? 127 : rng.uniform(-128, 127)));
    }
    test::CallBuilder cb;
    cb.in(x).in(table).out(y).attr(attr::kAxis, 3);
    std::vector<TensorView> pi, po;
    ASSERT_TRUE(k.supports(cb.plan_call(&pi, &po)));
    ASSERT_EQ(k.run(cb.call()), Status::kOk);
    for (int yy = 0; yy < h; ++yy) {
      for (int xx = 0; xx < w; ++xx) {
        int32_t qmax = -128;
        for (int c = 0; c < kc; ++c) qmax = std::max<int32_t>(qmax, x.at<int8_t>(0, yy, xx, c));
        int64_t sum = 0;
        double real_sum = 0.0;
        for (int c = 0; c < kc; ++c) {
          sum += t[size_t(qmax - x.at<int8_t>(0, yy, xx, c))];
          real_sum += std::exp(double(float(s_in)) * (x.at<int8_t>(0, yy, xx, c) - qmax));
        }
        for (int c = 0; c < kc; ++c) {
          const int64_t e = t[size_t(qmax - x.at<int8_t>(0, yy, xx, c))];
          int64_t v = (256 * e) / sum;  // round half up by remainder comparison
          if (2 * ((256 * e) % sum) >= sum) ++v;
          const int32_t expected = static_cast<int32_t>(std::min<int64_t>(v - 128, 127));
          const int32_t got = y.at<int8_t>(0, yy, xx, c);
          ASSERT_EQ(got, expected) << "pixel " << yy << "," << xx << " channel " << c;
          const double p =
              std::exp(double(float(s_in)) * (x.at<int8_t>(0, yy, xx, c) - qmax)) / real_sum;
          EXPECT_LE(std::fabs((got + 128) / 256.0 - p), 1.0 / 256.0 + 1e-6);
        }
      }
    }
    EXPECT_TRUE(y.canaries_intact());
  }
}

TEST(SoftmaxTest, S8RequiresOutputParamsAndAxis) {
  const KernelEntry& k = test::reference_entry(OpType::kSoftmax, KernelDomain::kS8);
  test::HostTensor x(DType::kS8, 1, 1, 1, 4), y(DType::kS8, 1, 1, 1, 4),
      t(DType::kS32, 1, 1, 1, 256);
  x.set_quant(0.1f, 0);
  y.set_quant(1.0f / 256.0f, -128);
  t.assign(test::softmax_exp_table(0.1));
  test::CallBuilder cb;
  cb.in(x).in(t).out(y).attr(attr::kAxis, -1);
  EXPECT_TRUE(k.supports(cb.call()));
  cb.attr(attr::kAxis, 0);
  EXPECT_FALSE(k.supports(cb.call()));
  cb.attr(attr::kAxis, 3);
  y.set_quant(1.0f / 255.0f, -128);
  cb.outputs[0] = y.view();
  EXPECT_FALSE(k.supports(cb.call()));
}

TEST(SoftmaxTest, F32MatchesDoubleModel) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kSoftmax, KernelDomain::kF32);
  EXPECT_STREQ(k.name, "softmax_f32_reference");
  for (int it = 0; it < test::iterations(100); ++it) {
    const int h = rng.size(9), w = rng.size(9), kc = rng.size(33);
    test::HostTensor x(DType::kF32, 1, h, w, kc, kc + rng.uniform(0, 2)),
        y(DType::kF32, 1, h, w, kc, kc + rng.uniform(0, 2));
    for (int64_t e = 0; e < x.view().elements(); ++e) x.flat<float>(e) = float(rng.real(-20, 20));
    test::CallBuilder cb;
    cb.in(x).out(y).attr(attr::kAxis, 3);
    ASSERT_EQ(k.run(cb.call()), Status::kOk);
    for (int yy = 0; yy < h; ++yy) {
      for (int xx = 0; xx < w; ++xx) {
        double m = -1e30, s = 0;
        for (int c = 0; c < kc; ++c) m = std::max(m, double(x.at<float>(0, yy, xx, c)));
        for (int c = 0; c < kc; ++c) s += std::exp(double(x.at<float>(0, yy, xx, c)) - m);
        for (int c = 0; c < kc; ++c) {
          const double p = std::exp(double(x.at<float>(0, yy, xx, c)) - m) / s;
          ASSERT_NEAR(double(y.at<float>(0, yy, xx, c)), p, 1e-6);
        }
      }
    }
    EXPECT_TRUE(y.canaries_intact());
  }
}

}  // namespace
}  // namespace deeptam
