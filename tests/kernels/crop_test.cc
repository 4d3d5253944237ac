// crop and resize_nearest reference kernels (window and decimation copies).
#include <gtest/gtest.h>

#include "deeptam/ops.h"
#include "lib/kernels/reference_kernels.h"
#include "support/kernel_test_util.h"

namespace deeptam {
namespace {

template <typename T>
void run(OpType op, KernelDomain d, DType dt, const char* name) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(op, d);
  EXPECT_STREQ(k.name, name);
  for (int it = 0; it < test::iterations(100); ++it) {
    const int n = rng.uniform(1, 2), h = rng.size(17), w = rng.size(17), c = rng.size(9);
    test::HostTensor x(dt, n, h, w, c, c + rng.uniform(0, 2));
    int oh, ow, a0, a1;
    if (op == OpType::kCrop) {
      oh = rng.uniform(1, h);
      ow = rng.uniform(1, w);
      a0 = rng.uniform(0, h - oh);
      a1 = rng.uniform(0, w - ow);
    } else {
      a0 = rng.pick(std::vector<int>{1, 2, 2, 3, 4});
      a1 = rng.pick(std::vector<int>{1, 2, 2, 3, 4});
      oh = (h + a0 - 1) / a0;  // ceil: the last sample is in range
      ow = (w + a1 - 1) / a1;
    }
    test::HostTensor y(dt, n, oh, ow, c, c + rng.uniform(0, 2));
    if (dt != DType::kF32) {
      x.set_quant(0.25f, 7);
      y.set_quant(0.25f, 7);
    }
    for (int64_t e = 0; e < x.view().elements(); ++e)
      x.flat<T>(e) = static_cast<T>(rng.uniform(-128, 127));
    test::CallBuilder cb;
    cb.in(x).out(y).attr(0, a0).attr(1, a1);
    std::vector<TensorView> pi, po;
    ASSERT_TRUE(k.supports(cb.plan_call(&pi, &po)));
    ASSERT_EQ(k.run(cb.call()), Status::kOk);
    for (int b = 0; b < n; ++b) {
      for (int yy = 0; yy < oh; ++yy) {
        for (int xx = 0; xx < ow; ++xx) {
          const int sy = op == OpType::kCrop ? yy + a0 : yy * a0,
                    sx = op == OpType::kCrop ? xx + a1 : xx * a1;
          for (int ch = 0; ch < c; ++ch) ASSERT_EQ(y.at<T>(b, yy, xx, ch), x.at<T>(b, sy, sx, ch));
        }
      }
    }
    EXPECT_TRUE(y.canaries_intact());
    // One row too many does not fit.
    test::HostTensor big(dt, n, op == OpType::kCrop ? h - a0 + 1 : oh + 1, ow, c);
    if (dt != DType::kF32) big.set_quant(0.25f, 7);
    cb.outputs[0] = big.view();
    EXPECT_FALSE(k.supports(cb.call()));
  }
}

TEST(CropTest, S8) {
  run<int8_t>(OpType::kCrop, KernelDomain::kS8, DType::kS8, "crop_s8_reference");
}
TEST(CropTest, F32) {
  run<float>(OpType::kCrop, KernelDomain::kF32, DType::kF32, "crop_f32_reference");
}
TEST(ResizeNearestTest, S8) {
  run<int8_t>(OpType::kResizeNearest, KernelDomain::kS8, DType::kS8, "resize_nearest_s8_reference");
}
TEST(ResizeNearestTest, U8) {
  run<uint8_t>(OpType::kResizeNearest, KernelDomain::kS8, DType::kU8,
               "resize_nearest_s8_reference");
}
TEST(ResizeNearestTest, F32) {
  run<float>(OpType::kResizeNearest, KernelDomain::kF32, DType::kF32,
             "resize_nearest_f32_reference");
}

}  // namespace
}  // namespace deeptam
