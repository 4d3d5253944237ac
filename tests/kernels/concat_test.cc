// concat reference kernels: copies into channel slices, zero-copy aliased inputs are left as is,
// quantization must match.
#include <gtest/gtest.h>

#include "deeptam/ops.h"
#include "lib/kernels/reference_kernels.h"
#include "support/kernel_test_util.h"

namespace deeptam {
namespace {

template <typename T>
void run_random(KernelDomain d, DType dt, const char* name) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kConcat, d);
  EXPECT_STREQ(k.name, name);
  for (int it = 0; it < test::iterations(100); ++it) {
    const int n = rng.uniform(1, 2), h = rng.size(9), w = rng.size(9), count = rng.uniform(2, 8);
    std::vector<test::HostTensor> xs;
    int total = 0;
    for (int i = 0; i < count; ++i) {
      const int c = rng.size(17);
      xs.emplace_back(dt, n, h, w, c, c + rng.uniform(0, 2));
      if (dt != DType::kF32) xs.back().set_quant(0.5f, -3);
      for (int64_t e = 0; e < xs.back().view().elements(); ++e)
        xs.back().flat<T>(e) = static_cast<T>(rng.uniform(-100, 100));
      total += c;
    }
    test::HostTensor y(dt, n, h, w, total, total + rng.uniform(0, 3));
    if (dt != DType::kF32) y.set_quant(0.5f, -3);
    test::CallBuilder cb;
    for (const test::HostTensor& x : xs) cb.in(x);
    cb.out(y).attr(attr::kAxis, 3);
    std::vector<TensorView> pi, po;
    ASSERT_TRUE(k.supports(cb.plan_call(&pi, &po)));
    ASSERT_EQ(k.run(cb.call()), Status::kOk);
    for (int b = 0; b < n; ++b) {
      for (int yy = 0; yy < h; ++yy) {
        for (int xx = 0; xx < w; ++xx) {
          int off = 0;
          for (const test::HostTensor& x : xs) {
            for (int c = 0; c < x.view().c; ++c)
              ASSERT_EQ(y.at<T>(b, yy, xx, off + c), x.at<T>(b, yy, xx, c));
            off += x.view().c;
          }
        }
      }
    }
    EXPECT_TRUE(y.canaries_intact());
  }
}

TEST(ConcatTest, S8Random) {
  run_random<int8_t>(KernelDomain::kS8, DType::kS8, "concat_s8_reference");
}
TEST(ConcatTest, F32Random) {
  run_random<float>(KernelDomain::kF32, DType::kF32, "concat_f32_reference");
}

TEST(ConcatTest, AliasedSliceIsLeftAlone) {
  const KernelEntry& k = test::reference_entry(OpType::kConcat, KernelDomain::kS8);
  test::HostTensor y(DType::kS8, 1, 2, 3, 5), b(DType::kS8, 1, 2, 3, 2);
  y.set_quant(0.1f, 0);
  b.set_quant(0.1f, 0);
  for (int64_t e = 0; e < 30; ++e) y.flat<int8_t>(e) = static_cast<int8_t>(e);
  for (int64_t e = 0; e < 12; ++e) b.flat<int8_t>(e) = static_cast<int8_t>(-1 - e);
  // Input 0 is the zero-copy slice [0, 3) of y, produced in place.
  TensorView a = y.view();
  a.c = 3;
  test::CallBuilder cb;
  cb.inputs.push_back(a);
  cb.in(b).out(y).attr(attr::kAxis, 3);
  ASSERT_EQ(k.run(cb.call()), Status::kOk);
  for (int p = 0; p < 6; ++p) {
    for (int c = 0; c < 3; ++c) EXPECT_EQ(y.flat<int8_t>(p * 5 + c), p * 5 + c);
    for (int c = 0; c < 2; ++c) EXPECT_EQ(y.flat<int8_t>(p * 5 + 3 + c), -1 - (p * 2 + c));
  }
}

TEST(ConcatTest, RejectsMismatchedQuantOrAxis) {
  const KernelEntry& k = test::reference_entry(OpType::kConcat, KernelDomain::kS8);
  test::HostTensor a(DType::kS8, 1, 2, 2, 3), b(DType::kS8, 1, 2, 2, 2), y(DType::kS8, 1, 2, 2, 5);
  a.set_quant(0.1f, 0);
  b.set_quant(0.1f, 0);
  y.set_quant(0.1f, 0);
  test::CallBuilder cb;
  cb.in(a).in(b).out(y).attr(attr::kAxis, 3);
  EXPECT_TRUE(k.supports(cb.call()));
  cb.attr(attr::kAxis, 0);
  EXPECT_FALSE(k.supports(cb.call()));
  cb.attr(attr::kAxis, -1);
  b.set_quant(0.2f, 0);
  cb.inputs[1] = b.view();
  EXPECT_FALSE(k.supports(cb.call()));
}

}  // namespace
}  // namespace deeptam
