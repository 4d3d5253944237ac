// abs_tanh reference kernels: s8 is exactly the table lookup for all 256 input values; f32
// against double |tanh|.
#include <gtest/gtest.h>

#include <cmath>

#include "deeptam/ops.h"
#include "lib/kernels/reference_kernels.h"
#include "support/kernel_test_util.h"
#include "support/quant_helpers.h"

namespace deeptam {
namespace {

TEST(AbsTanhTest, S8IsTableLookupForEveryValue) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kAbsTanh, KernelDomain::kS8);
  EXPECT_STREQ(k.name, "abs_tanh_s8_reference");
  for (int it = 0; it < 20; ++it) {
    const float s_in = float(rng.real(0.005, 0.1)), s_out = 1.0f / 255.0f;
    const int32_t zp_in = rng.pick(std::vector<int32_t>{-128, 127, rng.uniform(-128, 127)});
    test::HostTensor x(DType::kS8, 1, 16, 16, 1, rng.uniform(1, 3)), lut(DType::kS8, 1, 1, 1, 256),
        y(DType::kS8, 1, 16, 16, 1, rng.uniform(1, 3));
    x.set_quant(s_in, zp_in);
    y.set_quant(s_out, -128);
    const std::vector<int8_t> table = test::abs_tanh_table(s_in, zp_in, s_out, -128);
    lut.assign(table);
    for (int64_t e = 0; e < 256; ++e) x.flat<int8_t>(e) = static_cast<int8_t>(e - 128);
    test::CallBuilder cb;
    cb.in(x).in(lut).out(y);
    ASSERT_TRUE(k.supports(cb.call()));
    ASSERT_EQ(k.run(cb.call()), Status::kOk);
    for (int64_t e = 0; e < 256; ++e) {
      ASSERT_EQ(y.flat<int8_t>(e), table[size_t(e)]) << "q " << e - 128;
      const double real = std::fabs(std::tanh(double(s_in) * double(e - 128 - zp_in)));
      EXPECT_LE(std::fabs(double(s_out) * (y.flat<int8_t>(e) + 128) - real),
                0.5 * double(s_out) + 1e-7);
    }
    EXPECT_TRUE(y.canaries_intact());
  }
}

TEST(AbsTanhTest, F32MatchesDouble) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kAbsTanh, KernelDomain::kF32);
  EXPECT_STREQ(k.name, "abs_tanh_f32_reference");
  test::HostTensor x(DType::kF32, 1, 7, 13, 3, 5), y(DType::kF32, 1, 7, 13, 3, 4);
  for (int64_t e = 0; e < x.view().elements(); ++e) x.flat<float>(e) = float(rng.real(-6, 6));
  test::CallBuilder cb;
  cb.in(x).out(y);
  ASSERT_EQ(k.run(cb.call()), Status::kOk);
  for (int64_t e = 0; e < x.view().elements(); ++e) {
    ASSERT_NEAR(double(y.flat<float>(e)), std::fabs(std::tanh(double(x.flat<float>(e)))), 1e-6);
  }
  EXPECT_TRUE(y.canaries_intact());
}

}  // namespace
}  // namespace deeptam
