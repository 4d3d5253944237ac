// tconv2d reference kernels against the scatter-form models of tests/support/naive_conv (the
// kernels gather, the models scatter: two independent formulations).
#include <gtest/gtest.h>

#include "deeptam/ops.h"
#include "lib/kernels/reference_kernels.h"
#include "support/conv_case.h"
#include "support/kernel_test_util.h"

namespace deeptam {
namespace {

TEST(TConv2dTest, S8MatchesExactModel) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kTConv2d, KernelDomain::kS8);
  EXPECT_STREQ(k.name, "tconv2d_s8_reference");
  for (int i = 0; i < test::iterations(400); ++i) {
    SCOPED_TRACE(i);
    test::check_conv_s8(k, test::random_conv_s8_case(rng, test::random_tconv_shape(rng)));
    if (HasFatalFailure()) return;
  }
}

TEST(TConv2dTest, F32MatchesDoubleModel) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kTConv2d, KernelDomain::kF32);
  EXPECT_STREQ(k.name, "tconv2d_f32_reference");
  for (int i = 0; i < test::iterations(300); ++i) {
    SCOPED_TRACE(i);
    test::check_conv_f32(k, rng, test::random_tconv_shape(rng));
    if (HasFatalFailure()) return;
  }
}

// ARCHITECTURE §3.3: k4 s2 SAME, even output row 2m takes (i, u) = (m, 1), (m - 1, 3).
TEST(TConv2dTest, F32GatherTapsOfDeepTamUpconv) {
  const KernelEntry& k = test::reference_entry(OpType::kTConv2d, KernelDomain::kF32);
  test::HostTensor x(DType::kF32, 1, 3, 1, 1), w(DType::kF32, 1, 4, 1, 1),
      b(DType::kF32, 1, 1, 1, 1), y(DType::kF32, 1, 6, 1, 1);
  x.assign<float>({1.0f, 10.0f, 100.0f});
  w.assign<float>({1.0f, 2.0f, 3.0f, 4.0f});  // w[u] for u = 0..3
  b.assign<float>({0.0f});
  test::CallBuilder cb;
  cb.in(x)
      .in(w)
      .in(b)
      .out(y)
      .attr(attr::kStrideH, 2)
      .attr(attr::kStrideW, 1)
      .attr(attr::kPadTop, 1);
  ASSERT_EQ(k.run(cb.call()), Status::kOk);
  const std::vector<float> got = y.to_vector<float>();
  // Y=0: (0,1) -> 2; Y=1: (1,0),(0,2) -> 10+3; Y=2: (1,1),(0,3) -> 20+4; Y=3: (2,0),(1,2) -> 100+30
  // Y=4: (2,1),(1,3) -> 200+40; Y=5: (2,2) -> 300 (i = 3 is outside).
  const std::vector<float> expected = {2.0f, 13.0f, 24.0f, 130.0f, 240.0f, 300.0f};
  EXPECT_EQ(got, expected);
}

TEST(TConv2dTest, RejectsBottomRightPads) {
  const KernelEntry& k = test::reference_entry(OpType::kTConv2d, KernelDomain::kF32);
  test::HostTensor x(DType::kF32, 1, 3, 3, 2), w(DType::kF32, 2, 4, 4, 2),
      b(DType::kF32, 1, 1, 1, 2), y(DType::kF32, 1, 6, 6, 2);
  test::CallBuilder cb;
  cb.in(x).in(w).in(b).out(y).attr(attr::kStrideH, 2).attr(attr::kStrideW, 2);
  EXPECT_TRUE(k.supports(cb.call()));
  cb.attr(attr::kPadBottom, 1);
  EXPECT_FALSE(k.supports(cb.call()));
}

}  // namespace
}  // namespace deeptam
