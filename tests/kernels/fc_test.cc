// fc (dense) reference kernels: both flatten orders, s8 bit-exact against an independent integer
// model, f32 against double.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "deeptam/ops.h"
#include "lib/kernels/reference_kernels.h"
#include "support/kernel_test_util.h"
#include "support/naive_conv.h"
#include "support/quant_helpers.h"

namespace deeptam {
namespace {

struct FcShape {
  int n, h, w, c, nout;
  FlattenOrder order;
};

FcShape random_fc_shape(test::Rng& rng) {
  FcShape s;
  s.n = rng.chance(0.2) ? 2 : 1;
  s.h = rng.size(9);
  s.w = rng.size(9);
  s.c = rng.size(17);
  s.nout = rng.size(31);
  s.order = rng.chance(0.5) ? FlattenOrder::kNhwc : FlattenOrder::kChannelMajor;
  return s;
}

size_t flat_index(const FcShape& s, int y, int x, int c) {
  return s.order == FlattenOrder::kChannelMajor ? (static_cast<size_t>(c) * s.h + y) * s.w + x
                                                : (static_cast<size_t>(y) * s.w + x) * s.c + c;
}

TEST(FcTest, S8MatchesExactModel) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kFullyConnected, KernelDomain::kS8);
  EXPECT_STREQ(k.name, "fc_s8_reference");
  for (int it = 0; it < test::iterations(300); ++it) {
    const FcShape s = random_fc_shape(rng);
    SCOPED_TRACE(testing::Message() << it << " fc " << s.n << "x" << s.h << "x" << s.w << "x" << s.c
                                    << " -> " << s.nout << " order " << static_cast<int>(s.order));
    const int nin = s.h * s.w * s.c;
    const bool per_channel = rng.chance(0.3);
    std::vector<int32_t> zp(static_cast<size_t>(s.c));
    const int32_t zp0 = rng.pick(std::vector<int32_t>{-128, 127, rng.uniform(-128, 127)});
    for (int32_t& z : zp)
      z = per_channel ? rng.pick(std::vector<int32_t>{-128, 127, rng.uniform(-128, 127)}) : zp0;
    const int xmode = rng.uniform(0, 4);
    const int32_t xps = s.c + (rng.chance(0.3) ? rng.uniform(1, 3) : 0);
    const int32_t yps = s.nout + (rng.chance(0.3) ? rng.uniform(1, 3) : 0);
    test::HostTensor x(DType::kS8, s.n, s.h, s.w, s.c, xps), w(DType::kS8, s.nout, 1, 1, nin),
        b(DType::kS32, 1, 1, 1, s.nout), rq(DType::kS32, 1, 1, s.nout, 4),
        y(DType::kS8, s.n, 1, 1, s.nout, yps);
    if (per_channel) {
      x.set_quant(std::vector<float>(zp.size(), 0.1f), zp, 3);
    } else {
      x.set_quant(0.1f, zp0);
    }
    const int32_t zp_out = rng.pick(std::vector<int32_t>{-128, 127, rng.uniform(-128, 127)});
    y.set_quant(0.1f, zp_out);
    std::vector<int32_t> xv(static_cast<size_t>(x.view().elements()));
    for (int32_t& v : xv) v = xmode == 0 ? -128 : (xmode == 1 ? 127 : rng.uniform(-128, 127));
    std::vector<int32_t> wv(static_cast<size_t>(s.nout) * nin);
    for (int32_t& v : wv) v = rng.uniform(-127, 127);
    const int64_t max_sum = int64_t{nin} * 127 * 255;
    const bool near = rng.chance(0.2);
    std::vector<int32_t> bv(static_cast<size_t>(s.nout)), table(static_cast<size_t>(4 * s.nout));
    const Activation act = static_cast<Activation>(rng.uniform(0, 2));
    for (size_t o = 0; o < bv.size(); ++o) {
      const int64_t lim = std::numeric_limits<int32_t>::max() - max_sum;
      bv[o] =
          near ? static_cast<int32_t>(rng.chance(0.5) ? lim : -lim) : rng.uniform(-100000, 100000);
      const double real =
          (near ? 100.0 / 2147483647.0 : 100.0 / (std::sqrt(double(nin)) * 127 * 90)) *
          std::pow(2.0, rng.real(-2, 2));
      if (rng.chance(0.1)) {
        table[4 * o] = table[4 * o + 2] = std::numeric_limits<int32_t>::max();
        table[4 * o + 1] = table[4 * o + 3] = rng.pick(std::vector<int32_t>{-31, 30});
      } else {
        ASSERT_TRUE(test::quantize_multiplier(real, &table[4 * o], &table[4 * o + 1]));
        ASSERT_TRUE(test::quantize_multiplier(act == Activation::kLeakyRelu ? real * 0.1 : real,
                                              &table[4 * o + 2], &table[4 * o + 3]));
      }
    }
    for (size_t i = 0; i < xv.size(); ++i) x.flat<int8_t>(int64_t(i)) = static_cast<int8_t>(xv[i]);
    for (size_t i = 0; i < wv.size(); ++i) w.flat<int8_t>(int64_t(i)) = static_cast<int8_t>(wv[i]);
    b.assign(bv);
    rq.assign(table);
    test::CallBuilder cb;
    cb.in(x).in(w).in(b).in(rq).out(y);
    cb.attr(attr::kFlattenOrder, static_cast<int32_t>(s.order))
        .attr(attr::kFcActivation, static_cast<int32_t>(act));
    std::vector<TensorView> pi, po;
    ASSERT_TRUE(k.supports(cb.plan_call(&pi, &po)));
    ASSERT_EQ(k.run(cb.call()), Status::kOk);
    const int32_t qmin = act == Activation::kRelu ? zp_out : -128;
    for (int bi = 0; bi < s.n; ++bi) {
      for (int o = 0; o < s.nout; ++o) {
        int64_t acc = bv[static_cast<size_t>(o)];
        for (int yy = 0; yy < s.h; ++yy) {
          for (int xx = 0; xx < s.w; ++xx) {
            for (int c = 0; c < s.c; ++c) {
              const size_t xi = ((static_cast<size_t>(bi) * s.h + yy) * s.w + xx) * s.c + c;
              acc += int64_t{wv[static_cast<size_t>(o) * nin + flat_index(s, yy, xx, c)]} *
                     (xv[xi] - zp[static_cast<size_t>(c)]);
            }
          }
        }
        const size_t r = 4 * static_cast<size_t>(o) + (acc < 0 ? 2 : 0);
        const int32_t expected =
            test::naive_requant(acc, table[r], table[r + 1], zp_out, qmin, 127);
        ASSERT_EQ(int32_t{y.at<int8_t>(bi, 0, 0, o)}, expected)
            << "batch " << bi << " out " << o << " acc " << acc;
      }
    }
    EXPECT_TRUE(y.canaries_intact());
  }
}

TEST(FcTest, F32MatchesDoubleModel) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kFullyConnected, KernelDomain::kF32);
  EXPECT_STREQ(k.name, "fc_f32_reference");
  for (int it = 0; it < test::iterations(200); ++it) {
    SCOPED_TRACE(it);
    const FcShape s = random_fc_shape(rng);
    const int nin = s.h * s.w * s.c;
    test::HostTensor x(DType::kF32, s.n, s.h, s.w, s.c, s.c + rng.uniform(0, 2)),
        w(DType::kF32, s.nout, 1, 1, nin), b(DType::kF32, 1, 1, 1, s.nout),
        y(DType::kF32, s.n, 1, 1, s.nout, s.nout + rng.uniform(0, 2));
    std::vector<float> xv(static_cast<size_t>(x.view().elements())),
        wv(static_cast<size_t>(s.nout) * nin), bv(static_cast<size_t>(s.nout));
    for (float& v : xv) v = static_cast<float>(rng.real(-1, 1));
    for (float& v : wv) v = static_cast<float>(rng.real(-1, 1));
    for (float& v : bv) v = static_cast<float>(rng.real(-1, 1));
    x.assign(xv);
    w.assign(wv);
    b.assign(bv);
    const Activation act = static_cast<Activation>(rng.uniform(0, 2));
    const float alpha = 0.1f;
    test::CallBuilder cb;
    cb.in(x).in(w).in(b).out(y).attr(attr::kFlattenOrder, static_cast<int32_t>(s.order));
    cb.attr(attr::kFcActivation, static_cast<int32_t>(act)).attr_float(attr::kFcAlphaBits, alpha);
    ASSERT_EQ(k.run(cb.call()), Status::kOk);
    for (int bi = 0; bi < s.n; ++bi) {
      for (int o = 0; o < s.nout; ++o) {
        double acc = bv[static_cast<size_t>(o)], mag = std::fabs(acc);
        for (int yy = 0; yy < s.h; ++yy) {
          for (int xx = 0; xx < s.w; ++xx) {
            for (int c = 0; c < s.c; ++c) {
              const double term =
                  double(wv[static_cast<size_t>(o) * nin + flat_index(s, yy, xx, c)]) *
                  double(xv[((static_cast<size_t>(bi) * s.h + yy) * s.w + xx) * s.c + c]);
              acc += term;
              mag += std::fabs(term);
            }
          }
        }
        if (acc < 0 && act == Activation::kRelu) acc = 0;
        if (acc < 0 && act == Activation::kLeakyRelu) acc *= double(alpha);
        ASSERT_NEAR(double(y.at<float>(bi, 0, 0, o)), acc, 1e-5 * mag + 1e-6);
      }
    }
    EXPECT_TRUE(y.canaries_intact());
  }
}

}  // namespace
}  // namespace deeptam
