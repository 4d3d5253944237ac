// add reference kernels: s8 bit-exact against an independent model of the documented integer
// scheme (lib/kernels/params/add.h), accuracy of s8 against the float sum, f32 exact sums.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "deeptam/ops.h"
#include "lib/kernels/reference_kernels.h"
#include "support/kernel_test_util.h"
#include "support/naive_conv.h"
#include "support/quant_helpers.h"

namespace deeptam {
namespace {

struct AddCase {
  int n, h, w, c, summands;
  std::vector<float> scales;
  std::vector<int32_t> zps;
  float s_out;
  int32_t zp_out;
  std::vector<int32_t> table;
  bool extreme;
};

AddCase random_add_case(test::Rng& rng) {
  AddCase a;
  a.n = rng.chance(0.2) ? 2 : 1;
  a.h = rng.size(9);
  a.w = rng.size(9);
  a.c = rng.size(33);
  a.summands = rng.uniform(2, 4);
  a.extreme = rng.chance(0.2);
  double s_max = 0.0;
  for (int i = 0; i < a.summands; ++i) {
    a.scales.push_back(static_cast<float>(rng.real(0.005, 0.1)));
    a.zps.push_back(rng.pick(std::vector<int32_t>{-128, 127, rng.uniform(-128, 127)}));
    s_max = std::max(s_max, double(a.scales.back()));
  }
  a.s_out = static_cast<float>(rng.real(0.01, 0.3));
  a.zp_out = rng.pick(std::vector<int32_t>{-128, 127, rng.uniform(-128, 127)});
  // Recommended scheme: M_i = s_i / (2 s_max), M_out = 2 s_max / (2^20 s_out).
  a.table.resize(static_cast<size_t>(2 * (a.summands + 1)));
  for (int i = 0; i < a.summands; ++i) {
    if (a.extreme) {
      a.table[2 * i] =
          rng.pick(std::vector<int32_t>{1 << 30, std::numeric_limits<int32_t>::max(), 0});
      a.table[2 * i + 1] = rng.pick(std::vector<int32_t>{-31, 0, rng.uniform(-31, 0)});
    } else {
      EXPECT_TRUE(test::quantize_multiplier(double(a.scales[size_t(i)]) / (2 * s_max),
                                            &a.table[2 * i], &a.table[2 * i + 1]));
    }
  }
  const size_t last = static_cast<size_t>(2 * a.summands);
  if (a.extreme) {
    a.table[last] = rng.pick(std::vector<int32_t>{1 << 30, std::numeric_limits<int32_t>::max()});
    a.table[last + 1] = rng.pick(std::vector<int32_t>{-31, 30, rng.uniform(-31, 30)});
  } else {
    EXPECT_TRUE(test::quantize_multiplier(2 * s_max / (std::ldexp(1.0, 20) * a.s_out),
                                          &a.table[last], &a.table[last + 1]));
  }
  return a;
}

TEST(AddTest, S8MatchesExactModel) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kAdd, KernelDomain::kS8);
  EXPECT_STREQ(k.name, "add_s8_reference");
  for (int it = 0; it < test::iterations(300); ++it) {
    SCOPED_TRACE(it);
    const AddCase a = random_add_case(rng);
    std::vector<test::HostTensor> xs;
    std::vector<std::vector<int32_t>> values;
    for (int i = 0; i < a.summands; ++i) {
      xs.emplace_back(DType::kS8, a.n, a.h, a.w, a.c,
                      a.c + (rng.chance(0.3) ? rng.uniform(1, 3) : 0));
      xs.back().set_quant(a.scales[size_t(i)], a.zps[size_t(i)]);
      const int mode = rng.uniform(0, 4);
      std::vector<int32_t> v(static_cast<size_t>(xs.back().view().elements()));
      for (int32_t& e : v) e = mode == 0 ? -128 : (mode == 1 ? 127 : rng.uniform(-128, 127));
      for (size_t j = 0; j < v.size(); ++j)
        xs.back().flat<int8_t>(int64_t(j)) = static_cast<int8_t>(v[j]);
      values.push_back(v);
    }
    test::HostTensor table(DType::kS32, 1, 1, a.summands + 1, 2);
    table.assign(a.table);
    test::HostTensor y(DType::kS8, a.n, a.h, a.w, a.c,
                       a.c + (rng.chance(0.3) ? rng.uniform(1, 3) : 0));
    y.set_quant(a.s_out, a.zp_out);
    test::CallBuilder cb;
    for (const test::HostTensor& x : xs) cb.in(x);
    cb.in(table).out(y);
    std::vector<TensorView> pi, po;
    ASSERT_TRUE(k.supports(cb.plan_call(&pi, &po)));
    ASSERT_EQ(k.run(cb.call()), Status::kOk);
    for (size_t e = 0; e < values[0].size(); ++e) {
      int64_t sum = 0;
      for (int i = 0; i < a.summands; ++i) {
        const int64_t d = int64_t{values[size_t(i)][e] - a.zps[size_t(i)]} * 1048576;
        sum += test::naive_round(d, a.table[2 * i], a.table[2 * i + 1]);
      }
      ASSERT_LE(std::llabs(sum), int64_t{1} << 30);
      const int32_t expected = test::naive_requant(
          sum, a.table[2 * a.summands], a.table[2 * a.summands + 1], a.zp_out, -128, 127);
      ASSERT_EQ(int32_t{y.flat<int8_t>(int64_t(e))}, expected) << "element " << e << " sum " << sum;
      if (!a.extreme) {
        // Accuracy: within one output step of the real sum (clamped to the output range).
        double real = 0.0;
        for (int i = 0; i < a.summands; ++i)
          real += double(a.scales[size_t(i)]) * (values[size_t(i)][e] - a.zps[size_t(i)]);
        const double lo = double(a.s_out) * (-128 - a.zp_out),
                     hi = double(a.s_out) * (127 - a.zp_out);
        real = std::clamp(real, lo, hi);
        EXPECT_LE(std::fabs(double(a.s_out) * (expected - a.zp_out) - real),
                  0.5 * a.s_out + 1e-3 * a.s_out);
      }
    }
    EXPECT_TRUE(y.canaries_intact());
  }
}

TEST(AddTest, S8RejectsPositiveSummandShift) {
  const KernelEntry& k = test::reference_entry(OpType::kAdd, KernelDomain::kS8);
  test::HostTensor a(DType::kS8, 1, 2, 2, 3), b(DType::kS8, 1, 2, 2, 3), t(DType::kS32, 1, 1, 3, 2),
      y(DType::kS8, 1, 2, 2, 3);
  a.set_quant(0.1f, 0);
  b.set_quant(0.1f, 0);
  y.set_quant(0.1f, 0);
  t.assign<int32_t>({1 << 30, 0, 1 << 30, 0, 1 << 30, 5});
  test::CallBuilder cb;
  cb.in(a).in(b).in(t).out(y);
  EXPECT_TRUE(k.supports(cb.call()));
  t.assign<int32_t>({1 << 30, 1, 1 << 30, 0, 1 << 30, 5});
  EXPECT_FALSE(k.supports(cb.call()));
  EXPECT_EQ(k.run(cb.call()), Status::kInvalidArgument);
}

TEST(AddTest, F32SumsInOrder) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& k = test::reference_entry(OpType::kAdd, KernelDomain::kF32);
  EXPECT_STREQ(k.name, "add_f32_reference");
  for (int it = 0; it < test::iterations(100); ++it) {
    const int n = rng.uniform(2, 4), h = rng.size(9), w = rng.size(9), c = rng.size(17);
    std::vector<test::HostTensor> xs;
    for (int i = 0; i < n; ++i) {
      xs.emplace_back(DType::kF32, 1, h, w, c, c + rng.uniform(0, 2));
      for (int64_t e = 0; e < xs.back().view().elements(); ++e)
        xs.back().flat<float>(e) = float(rng.real(-10, 10));
    }
    test::HostTensor y(DType::kF32, 1, h, w, c, c + rng.uniform(0, 2));
    test::CallBuilder cb;
    for (const test::HostTensor& x : xs) cb.in(x);
    cb.out(y);
    ASSERT_EQ(k.run(cb.call()), Status::kOk);
    for (int64_t e = 0; e < y.view().elements(); ++e) {
      float s = xs[0].flat<float>(e);
      for (int i = 1; i < n; ++i) s += xs[size_t(i)].flat<float>(e);
      ASSERT_EQ(y.flat<float>(e), s);
    }
    EXPECT_TRUE(y.canaries_intact());
  }
}

}  // namespace
}  // namespace deeptam
