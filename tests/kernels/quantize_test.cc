// quantize / dequantize reference kernels: ties to even, NaN and saturation, per-channel
// params, zero-point changes of integer inputs, exact dequantization.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "deeptam/dispatch.h"
#include "deeptam/ops.h"
#include "lib/kernels/reference_kernels.h"
#include "support/kernel_test_util.h"

namespace deeptam {
namespace {

// Independent model: v = x / s in float, ties-to-even written out with floor.
int32_t model_quantize(float x, float s, int32_t zp) {
  const float v = x / s;
  if (std::isnan(v)) return zp;
  if (v > 1e6f) return 127;
  if (v < -1e6f) return -128;
  const double f = std::floor(double(v));
  const double frac = double(v) - f;
  double r = frac > 0.5 ? f + 1 : (frac < 0.5 ? f : (std::fmod(f, 2.0) == 0.0 ? f : f + 1));
  long q = long(r) + zp;
  return int32_t(q < -128 ? -128 : (q > 127 ? 127 : q));
}

TEST(QuantizeTest, F32HandPickedCases) {
  const KernelEntry& k = test::reference_entry(OpType::kQuantize, KernelDomain::kS8);
  EXPECT_STREQ(k.name, "quantize_s8_reference");
  test::HostTensor x(DType::kF32, 1, 1, 1, 10), y(DType::kS8, 1, 1, 1, 10);
  x.assign<float>({0.5f, 1.5f, -0.5f, -2.5f, 2.5f, 1e30f, -1e30f,
                   std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                   0.49f});
  y.set_quant(1.0f, 3);
  test::CallBuilder cb;
  cb.in(x).out(y);
  ASSERT_EQ(k.run(cb.call()), Status::kOk);
  const std::vector<int8_t> expected = {3, 5, 3, 1, 5, 127, -128, 3, 127, 3};
  EXPECT_EQ(y.to_vector<int8_t>(), expected);
}

TEST(QuantizeTest, F32RandomPerTensorAndPerChannel) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kQuantize, KernelDomain::kS8);
  for (int it = 0; it < test::iterations(100); ++it) {
    const int h = rng.size(9), w = rng.size(9), c = rng.size(9);
    const bool per_channel = rng.chance(0.5);
    test::HostTensor x(DType::kF32, 1, h, w, c, c + rng.uniform(0, 2)),
        y(DType::kS8, 1, h, w, c, c + rng.uniform(0, 2));
    std::vector<float> s(size_t(per_channel ? c : 1));
    std::vector<int32_t> zp(s.size());
    for (size_t i = 0; i < s.size(); ++i) {
      s[i] = float(rng.real(0.001, 0.1));
      zp[i] = rng.pick(std::vector<int32_t>{-128, 127, rng.uniform(-128, 127)});
    }
    y.set_quant(s, zp, 3);
    for (int64_t e = 0; e < x.view().elements(); ++e) {
      // Mix exact ties (integers + 0.5 steps) with random values.
      const size_t ch = per_channel ? size_t(e % c) : 0;
      x.flat<float>(e) =
          rng.chance(0.3) ? s[ch] * (float(rng.uniform(-300, 300)) + 0.5f) : float(rng.real(-3, 3));
    }
    test::CallBuilder cb;
    cb.in(x).out(y);
    ASSERT_TRUE(k.supports(cb.call()));
    ASSERT_EQ(k.run(cb.call()), Status::kOk);
    for (int64_t e = 0; e < x.view().elements(); ++e) {
      const size_t ch = per_channel ? size_t(e % c) : 0;
      ASSERT_EQ(int32_t{y.flat<int8_t>(e)}, model_quantize(x.flat<float>(e), s[ch], zp[ch]))
          << x.flat<float>(e);
    }
    EXPECT_TRUE(y.canaries_intact());
  }
}

TEST(QuantizeTest, IntegerInputsChangeZeroPointOnly) {
  const KernelEntry& k = test::reference_entry(OpType::kQuantize, KernelDomain::kS8);
  test::HostTensor x(DType::kU8, 1, 1, 4, 3), y(DType::kS8, 1, 1, 4, 3, 5);
  x.set_quant({0.1f, 0.2f, 0.3f}, {128, 0, 255}, 3);
  y.set_quant({0.1f, 0.2f, 0.3f}, {0, -128, 127}, 3);
  x.assign<uint8_t>({0, 0, 0, 128, 128, 128, 255, 255, 255, 200, 100, 50});
  test::CallBuilder cb;
  cb.in(x).out(y);
  ASSERT_TRUE(k.supports(cb.call()));
  ASSERT_EQ(k.run(cb.call()), Status::kOk);
  const std::vector<int8_t> expected = {-128, -128, -128, 0, 0, 0, 127, 127, 127, 72, -28, -78};
  EXPECT_EQ(y.to_vector<int8_t>(), expected);
  EXPECT_TRUE(y.canaries_intact());
  y.set_quant({0.1f, 0.25f, 0.3f}, {0, -128, 127}, 3);  // a scale change is not a zero-point change
  cb.outputs[0] = y.view();
  EXPECT_FALSE(k.supports(cb.call()));
}

// Every vector port of the float32 quantize (quantize_s8_avx2, quantize_s8_neon) gives the
// reference's bytes: random shapes with dense and padded pixels (one long run or one run per
// pixel), per-tensor and per-channel parameters, ties, NaN, infinities, signed zeros, values
// past the int8 range, and a workspace filled with garbage; integer inputs are declined.
TEST(QuantizePortsTest, F32MatchesReferenceBitForBit) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  const KernelEntry& ref = test::reference_entry(OpType::kQuantize, KernelDomain::kS8);
  const std::vector<const KernelEntry*> ports =
      test::runnable_ports(default_kernels().list(OpType::kQuantize, KernelDomain::kS8));
  if (ports.empty()) GTEST_SKIP() << "no vector port of quantize s8 runs here";
  const float specials[] = {std::numeric_limits<float>::quiet_NaN(),
                            std::numeric_limits<float>::infinity(),
                            -std::numeric_limits<float>::infinity(),
                            0.0f,
                            -0.0f,
                            1e-40f,
                            -1e30f,
                            3.4e38f};
  for (const KernelEntry* k : ports) {
    SCOPED_TRACE(k->name);
    test::Rng rng(seed);
    int ran = 0;
    for (int it = 0; it < test::iterations(200); ++it) {
      const int n = rng.chance(0.2) ? 2 : 1, h = rng.size(9), w = rng.size(40),
                c = rng.chance(0.3) ? rng.uniform(1, 3) : rng.size(40);
      const bool per_channel = rng.chance(0.5), dense = rng.chance(0.5);
      test::HostTensor x(DType::kF32, n, h, w, c, dense ? c : c + rng.uniform(0, 3));
      test::HostTensor y_ref(DType::kS8, n, h, w, c, dense ? c : c + rng.uniform(1, 3));
      test::HostTensor y(DType::kS8, n, h, w, c, y_ref.view().pixel_stride);
      std::vector<float> sc(size_t(per_channel ? c : 1));
      std::vector<int32_t> zp(sc.size());
      for (size_t i = 0; i < sc.size(); ++i) {
        sc[i] = float(rng.real(0.001, 0.2));
        zp[i] = rng.pick(std::vector<int32_t>{-128, 127, 0, rng.uniform(-128, 127)});
      }
      y_ref.set_quant(sc, zp, 3);
      y.set_quant(sc, zp, 3);
      for (int64_t e = 0; e < x.view().elements(); ++e) {
        const size_t ch = per_channel ? size_t(e % c) : 0;
        const int kind = rng.uniform(0, 9);
        x.flat<float>(e) = kind == 0  ? specials[rng.uniform(0, 7)]
                           : kind < 4 ? sc[ch] * (float(rng.uniform(-200, 200)) + 0.5f)
                                      : float(rng.real(-40, 40));
      }
      test::CallBuilder cr, cp;
      cr.in(x).out(y_ref);
      cp.in(x).out(y);
      ASSERT_TRUE(k->supports(cp.call()));
      ASSERT_EQ(ref.run(cr.call()), Status::kOk);
      const size_t ws_bytes = k->workspace(cp.call());
      std::vector<uint8_t> ws(ws_bytes + 64, 0xA5);
      KernelCall call = cp.call();
      call.workspace = ws.data();
      call.workspace_bytes = ws_bytes;
      ASSERT_EQ(k->run(call), Status::kOk);
      ASSERT_EQ(std::memcmp(y.view().data, y_ref.view().data, y.view().span_bytes()), 0)
          << n << "x" << h << "x" << w << "x" << c << (per_channel ? " per channel" : " per tensor")
          << (dense ? ", dense" : ", padded pixels");
      ASSERT_TRUE(y.canaries_intact());
      for (size_t b = ws_bytes; b < ws.size(); ++b) ASSERT_EQ(ws[b], 0xA5) << "workspace overrun";
      ++ran;
    }
    std::printf("[ %-8s ] %s: %d random cases byte-identical with the reference\n", "CASES",
                k->name, ran);
    test::HostTensor u(DType::kU8, 1, 1, 2, 3), v(DType::kS8, 1, 1, 2, 3);
    u.set_quant(0.1f, 128);
    v.set_quant(0.1f, 0);
    test::CallBuilder cu;
    cu.in(u).out(v);
    EXPECT_FALSE(k->supports(cu.call())) << "integer inputs are the reference's";
  }
}

TEST(DequantizeTest, ExactForAllValues) {
  const KernelEntry& k = test::reference_entry(OpType::kDequantize, KernelDomain::kS8);
  EXPECT_STREQ(k.name, "dequantize_s8_reference");
  EXPECT_EQ(reference_kernels(OpType::kDequantize, KernelDomain::kF32).count, 0);
  test::HostTensor x(DType::kS8, 1, 16, 16, 1, 2), y(DType::kF32, 1, 16, 16, 1, 3);
  x.set_quant(0.037f, -7);
  for (int64_t e = 0; e < 256; ++e) x.flat<int8_t>(e) = static_cast<int8_t>(e - 128);
  test::CallBuilder cb;
  cb.in(x).out(y);
  ASSERT_EQ(k.run(cb.call()), Status::kOk);
  for (int64_t e = 0; e < 256; ++e) ASSERT_EQ(y.flat<float>(e), 0.037f * float(e - 128 + 7));
  EXPECT_TRUE(y.canaries_intact());
  test::HostTensor u(DType::kU8, 1, 1, 1, 2), v(DType::kF32, 1, 1, 1, 2);
  u.set_quant({0.5f, 2.0f}, {255, 0}, 3);
  u.assign<uint8_t>({0, 255});
  test::CallBuilder cu;
  cu.in(u).out(v);
  ASSERT_EQ(k.run(cu.call()), Status::kOk);
  EXPECT_EQ(v.to_vector<float>(), (std::vector<float>{-127.5f, 510.0f}));
}

}  // namespace
}  // namespace deeptam
