// conv2d reference kernels: s8 bit-exact against an independent integer model, f32 against a
// double model, and the int8 result against the float result within a stated error bound.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "deeptam/ops.h"
#include "lib/kernels/reference_kernels.h"
#include "support/conv_case.h"
#include "support/kernel_test_util.h"
#include "support/naive_conv.h"
#include "support/quant_helpers.h"

namespace deeptam {
namespace {

using test::ConvShape;

TEST(Conv2dTest, S8MatchesExactModel) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kConv2d, KernelDomain::kS8);
  EXPECT_STREQ(k.name, "conv2d_s8_reference");
  for (int i = 0; i < test::iterations(400); ++i) {
    SCOPED_TRACE(i);
    const ConvShape s = test::random_conv_shape(rng);
    test::check_conv_s8(k, test::random_conv_s8_case(rng, s));
    if (HasFatalFailure()) return;
  }
}

TEST(Conv2dTest, S8DeepTamShapes) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kConv2d, KernelDomain::kS8);
  // 3x1 s2 on even and odd heights (SAME pads 0,1 and 1,1), 1x7 s2, 1x1, 3x3 s1 (ARCHITECTURE
  // §3.1).
  struct Geo {
    int kh, kw, sh, sw, h, w;
  };
  for (const Geo g : {Geo{3, 1, 2, 1, 16, 5}, Geo{3, 1, 2, 1, 15, 4}, Geo{1, 7, 1, 2, 3, 20},
                      Geo{1, 1, 1, 1, 4, 4}, Geo{3, 3, 1, 1, 6, 7}, Geo{5, 1, 4, 1, 9, 3}}) {
    ConvShape s;
    s.in_h = g.h;
    s.in_w = g.w;
    s.in_c = 35;
    s.out_c = 16;
    s.k_h = g.kh;
    s.k_w = g.kw;
    s.s_h = g.sh;
    s.s_w = g.sw;
    test::tf_same_padding(s.in_h, s.k_h, s.s_h, &s.out_h, &s.pad_top, &s.pad_bottom);
    test::tf_same_padding(s.in_w, s.k_w, s.s_w, &s.out_w, &s.pad_left, &s.pad_right);
    test::check_conv_s8(k, test::random_conv_s8_case(rng, s));
  }
}

TEST(Conv2dTest, F32MatchesDoubleModel) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kConv2d, KernelDomain::kF32);
  EXPECT_STREQ(k.name, "conv2d_f32_reference");
  for (int i = 0; i < test::iterations(300); ++i) {
    SCOPED_TRACE(i);
    test::check_conv_f32(k, rng, test::random_conv_shape(rng));
    if (HasFatalFailure()) return;
  }
}

TEST(Conv2dTest, TfSamePaddingRule) {
  int out = 0, before = 0, after = 0;
  test::tf_same_padding(16, 3, 2, &out, &before, &after);
  EXPECT_EQ(out, 8);
  EXPECT_EQ(before, 0);
  EXPECT_EQ(after, 1);
  test::tf_same_padding(15, 3, 2, &out, &before, &after);
  EXPECT_EQ(out, 8);
  EXPECT_EQ(before, 1);
  EXPECT_EQ(after, 1);
  test::tf_same_padding(240, 7, 2, &out, &before, &after);
  EXPECT_EQ(before, 2);
  EXPECT_EQ(after, 3);
}

TEST(Conv2dTest, RejectsMalformedCalls) {
  const KernelEntry& k = test::reference_entry(OpType::kConv2d, KernelDomain::kS8);
  test::HostTensor x(DType::kS8, 1, 5, 5, 3), w(DType::kS8, 4, 3, 3, 3), b(DType::kS32, 1, 1, 1, 4),
      rq(DType::kS32, 1, 1, 4, 4), y(DType::kS8, 1, 3, 3, 4);
  x.set_quant(0.1f, 0);
  y.set_quant(0.1f, 0);
  test::CallBuilder cb;
  cb.in(x).in(w).in(b).in(rq).out(y).attr(attr::kStrideH, 1).attr(attr::kStrideW, 1);
  EXPECT_TRUE(k.supports(cb.call()));
  cb.attrs[attr::kStrideH] = 0;
  EXPECT_FALSE(k.supports(cb.call()));
  EXPECT_EQ(k.run(cb.call()), Status::kInvalidArgument);
  cb.attrs[attr::kStrideH] = 1;
  cb.attrs[attr::kPadTop] = 1;  // output height would be 4
  EXPECT_FALSE(k.supports(cb.call()));
  cb.attrs[attr::kPadTop] = 0;
  cb.attrs[attr::kActivation] = 7;
  EXPECT_FALSE(k.supports(cb.call()));
  cb.attrs[attr::kActivation] = 0;
  cb.inputs[0].quant.count = 0;  // unquantized s8 input
  EXPECT_FALSE(k.supports(cb.call()));
}

// Quantizes a random float conv, runs conv2d_s8 and conv2d_f32, and bounds the error of the
// dequantized s8 output:
//  (a) against f32 on the dequantized operands: <= 1 output step (0.5 for rounding, up to 0.5
//      more where the rounded zero point clamps the range ends), plus float noise;
//  (b) against f32 on the original floats: (a) plus the propagated input/weight/bias rounding
//      sum_taps(|w| s_in/2 + |x| s_w/2 + s_in s_w/4) + s_in s_w/2 (activations are 1-Lipschitz).
TEST(Conv2dTest, S8WithinBoundOfF32) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& ks8 = test::reference_entry(OpType::kConv2d, KernelDomain::kS8);
  const KernelEntry& kf32 = test::reference_entry(OpType::kConv2d, KernelDomain::kF32);
  for (int it = 0; it < test::iterations(60); ++it) {
    SCOPED_TRACE(it);
    const ConvShape s = test::random_conv_shape(rng, 33);
    SCOPED_TRACE(s.describe());
    const Activation act = static_cast<Activation>(rng.uniform(0, 2));
    const float alpha = 0.1f;
    const size_t nx = static_cast<size_t>(s.n) * s.in_h * s.in_w * s.in_c;
    const size_t taps = static_cast<size_t>(s.k_h) * s.k_w * s.in_c;
    const size_t nw = static_cast<size_t>(s.out_c) * taps;
    // Input range [a, b] containing 0, quantized asymmetrically per tensor.
    const double a = -rng.real(0.05, 1.5), bmax = rng.real(0.05, 1.5);
    const float s_in = static_cast<float>((bmax - a) / 255.0);
    const int32_t zp_in =
        std::clamp(static_cast<int32_t>(std::lround(-128.0 - a / s_in)), -128, 127);
    std::vector<float> xf(nx), wf(nw), bf(static_cast<size_t>(s.out_c));
    std::vector<int8_t> xq(nx), wq(nw);
    std::vector<int32_t> bq(static_cast<size_t>(s.out_c));
    std::vector<float> s_w(static_cast<size_t>(s.out_c));
    for (size_t i = 0; i < nx; ++i) {
      xf[i] = static_cast<float>(rng.real(a, bmax));
      xq[i] = static_cast<int8_t>(std::clamp<long>(std::lround(xf[i] / s_in) + zp_in, -128, 127));
    }
    const double wr = 1.0 / std::sqrt(static_cast<double>(taps));
    for (int o = 0; o < s.out_c; ++o) {
      float m = 0.0f;
      for (size_t t = 0; t < taps; ++t) {
        float& v = wf[static_cast<size_t>(o) * taps + t];
        v = static_cast<float>(rng.real(-wr, wr));
        m = std::max(m, std::fabs(v));
      }
      const size_t ou = static_cast<size_t>(o);
      s_w[ou] = m > 0.0f ? m / 127.0f : 1.0f;
      for (size_t t = 0; t < taps; ++t) {
        wq[ou * taps + t] = static_cast<int8_t>(std::lround(wf[ou * taps + t] / s_w[ou]));
      }
      bf[ou] = static_cast<float>(rng.real(-0.2, 0.2));
      bq[ou] = static_cast<int32_t>(
          std::lround(static_cast<double>(bf[ou]) / (static_cast<double>(s_in) * s_w[ou])));
    }
    // Float conv on the original floats, and on the dequantized operands.
    auto run_f32 = [&](const std::vector<float>& xv, const std::vector<float>& wv,
                       const std::vector<float>& bv) {
      test::HostTensor x(DType::kF32, s.n, s.in_h, s.in_w, s.in_c),
          w(DType::kF32, s.out_c, s.k_h, s.k_w, s.in_c), b(DType::kF32, 1, 1, 1, s.out_c),
          y(DType::kF32, s.n, s.out_h, s.out_w, s.out_c);
      x.assign(xv);
      w.assign(wv);
      b.assign(bv);
      test::CallBuilder cb;
      cb.in(x).in(w).in(b).out(y).attr(attr::kStrideH, s.s_h).attr(attr::kStrideW, s.s_w);
      cb.attr(attr::kPadTop, s.pad_top).attr(attr::kPadBottom, s.pad_bottom);
      cb.attr(attr::kPadLeft, s.pad_left).attr(attr::kPadRight, s.pad_right);
      cb.attr(attr::kActivation, static_cast<int32_t>(act)).attr_float(attr::kAlphaBits, alpha);
      EXPECT_EQ(kf32.run(cb.call()), Status::kOk);
      return y.to_vector<float>();
    };
    const std::vector<float> y_orig = run_f32(xf, wf, bf);
    std::vector<float> xd(nx), wd(nw), bd(static_cast<size_t>(s.out_c));
    for (size_t i = 0; i < nx; ++i) xd[i] = s_in * static_cast<float>(xq[i] - zp_in);
    for (size_t i = 0; i < nw; ++i) wd[i] = s_w[i / taps] * static_cast<float>(wq[i]);
    for (size_t o = 0; o < bd.size(); ++o)
      bd[o] = static_cast<float>(static_cast<double>(bq[o]) * s_in * s_w[o]);
    const std::vector<float> y_deq = run_f32(xd, wd, bd);
    // Output quantization from the float range (containing 0).
    float lo = 0.0f, hi = 0.0f;
    for (float v : y_deq) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    const float s_out = std::max(hi - lo, 1e-3f) / 255.0f;
    const int32_t zp_out =
        std::clamp(static_cast<int32_t>(std::lround(-128.0 - lo / s_out)), -128, 127);
    std::vector<int32_t> table(static_cast<size_t>(4 * s.out_c));
    for (size_t o = 0; o < s_w.size(); ++o) {
      const double m = static_cast<double>(s_in) * s_w[o] / s_out;
      ASSERT_TRUE(test::quantize_multiplier(m, &table[4 * o], &table[4 * o + 1]));
      ASSERT_TRUE(test::quantize_multiplier(act == Activation::kLeakyRelu ? m * 0.1 : m,
                                            &table[4 * o + 2], &table[4 * o + 3]));
    }
    test::HostTensor x(DType::kS8, s.n, s.in_h, s.in_w, s.in_c),
        w(DType::kS8, s.out_c, s.k_h, s.k_w, s.in_c), b(DType::kS32, 1, 1, 1, s.out_c),
        rq(DType::kS32, 1, 1, s.out_c, 4), y(DType::kS8, s.n, s.out_h, s.out_w, s.out_c);
    x.set_quant(s_in, zp_in);
    y.set_quant(s_out, zp_out);
    x.assign(xq);
    w.assign(wq);
    b.assign(bq);
    rq.assign(table);
    test::CallBuilder cb;
    cb.in(x).in(w).in(b).in(rq).out(y).attr(attr::kStrideH, s.s_h).attr(attr::kStrideW, s.s_w);
    cb.attr(attr::kPadTop, s.pad_top).attr(attr::kPadBottom, s.pad_bottom);
    cb.attr(attr::kPadLeft, s.pad_left).attr(attr::kPadRight, s.pad_right);
    cb.attr(attr::kActivation, static_cast<int32_t>(act));
    ASSERT_EQ(ks8.run(cb.call()), Status::kOk);
    // Propagated rounding bound (b), per output element, from the double model on magnitudes.
    std::vector<double> half_step_x(nx, 0.5 * s_in), abs_w(nw), abs_x(nx), half_step_w(nw),
        zero(bd.size(), 0.0);
    for (size_t i = 0; i < nw; ++i) {
      abs_w[i] = std::fabs(static_cast<double>(wf[i]));
      half_step_w[i] = 0.5 * s_w[i / taps];
    }
    for (size_t i = 0; i < nx; ++i) abs_x[i] = std::fabs(static_cast<double>(xf[i]));
    const std::vector<double> e1 = test::naive_conv_f64(s, half_step_x, abs_w, zero);
    const std::vector<double> e2 = test::naive_conv_f64(s, abs_x, half_step_w, zero);
    const std::vector<double> e3 = test::naive_conv_f64(s, half_step_x, half_step_w, zero);
    for (size_t i = 0; i < y_deq.size(); ++i) {
      const double deq =
          static_cast<double>(s_out) * (y.flat<int8_t>(static_cast<int64_t>(i)) - zp_out);
      const double bound_a = 1.0 * s_out + 1e-5;
      ASSERT_LE(std::fabs(deq - static_cast<double>(y_deq[i])), bound_a) << "element " << i;
      const double bound_b = bound_a + e1[i] + e2[i] + e3[i] + 0.5 * s_in * s_w[i % s_w.size()];
      ASSERT_LE(std::fabs(deq - static_cast<double>(y_orig[i])), bound_b) << "element " << i;
    }
  }
}

}  // namespace
}  // namespace deeptam
