// Every port entry of the default table for conv2d / tconv2d f32 against the reference kernel,
// bit for bit (memcmp of the whole output buffer: the gaps between pixels and the tail canaries
// must stay untouched), on random shapes with 1-70 output channels (blocks of 8 and every tail),
// strided views, -0.0 and exact zeros among the values; with the workspace packing, with
// init-time packed weights, and split into row tiles. Non-finite inputs must give NaN and
// infinity where the reference does. A port this host cannot run is printed as "[ NOT RUN  ]";
// the test is skipped when none runs (e.g. on ARM, which has no float ports).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/ops.h"
#include "support/conv_case.h"
#include "support/kernel_test_util.h"

namespace deeptam {
namespace {

using test::ConvShape;
using test::HostTensor;

std::vector<const KernelEntry*> float_ports(OpType op) {
  return test::runnable_ports(default_kernels().list(op, KernelDomain::kF32));
}

struct Case {
  HostTensor x, w, b;
  test::CallBuilder cb;  // output bound per run
  ConvShape s;
  int32_t y_stride = 0;
};

float random_value(test::Rng& rng, double range, bool non_finite) {
  if (rng.chance(0.05)) return rng.chance(0.5) ? 0.0f : -0.0f;
  if (non_finite && rng.chance(0.02)) {
    return rng.pick(std::vector<float>{std::numeric_limits<float>::infinity(),
                                       -std::numeric_limits<float>::infinity(),
                                       std::numeric_limits<float>::quiet_NaN()});
  }
  return static_cast<float>(rng.real(-range, range));
}

void fill(test::Rng& rng, HostTensor* t, double range, bool non_finite) {
  for (int64_t k = 0; k < t->view().elements(); ++k) {
    t->flat<float>(k) = random_value(rng, range, non_finite);
  }
}

void make_case(test::Rng& rng, const ConvShape& s, bool non_finite, Case* c) {
  c->s = s;
  const int32_t xps = s.in_c + (rng.chance(0.3) ? rng.uniform(1, 3) : 0);
  c->y_stride = s.out_c + (rng.chance(0.3) ? rng.uniform(1, 3) : 0);
  c->x = HostTensor(DType::kF32, s.n, s.in_h, s.in_w, s.in_c, xps);
  c->w = HostTensor(DType::kF32, s.out_c, s.k_h, s.k_w, s.in_c);
  c->b = HostTensor(DType::kF32, 1, 1, 1, s.out_c);
  fill(rng, &c->x, 1.0, non_finite);
  fill(rng, &c->w, 0.5, false);
  fill(rng, &c->b, 0.3, false);
  c->cb.in(c->x).in(c->w).in(c->b);
  const auto act = static_cast<Activation>(rng.uniform(0, 2));
  c->cb.attr(attr::kStrideH, s.s_h).attr(attr::kStrideW, s.s_w);
  c->cb.attr(attr::kPadTop, s.pad_top).attr(attr::kPadBottom, s.pad_bottom);
  c->cb.attr(attr::kPadLeft, s.pad_left).attr(attr::kPadRight, s.pad_right);
  c->cb.attr(attr::kActivation, static_cast<int32_t>(act))
      .attr_float(attr::kAlphaBits, static_cast<float>(rng.real(0.0, 0.5)));
}

// Runs `k` on the case into a fresh output; `pack`: init-time packed weights; `tiles` > 1:
// the output rows split into that many calls.
HostTensor run(const KernelEntry& k, const Case& c, bool pack, int32_t tiles) {
  HostTensor y(DType::kF32, c.s.n, c.s.out_h, c.s.out_w, c.s.out_c, c.y_stride);
  test::CallBuilder cb = c.cb;
  cb.out(y);
  std::vector<TensorView> pi, po;
  const KernelCall plan = cb.plan_call(&pi, &po, {1, 2});
  EXPECT_TRUE(k.supports(plan)) << k.name;
  std::vector<uint8_t> ws(k.workspace(plan) + 64), packed;
  auto aligned = [](std::vector<uint8_t>& v) {
    return reinterpret_cast<void*>((reinterpret_cast<uintptr_t>(v.data()) + 63) & ~uintptr_t{63});
  };
  KernelCall call = cb.call();
  call.workspace = aligned(ws);
  call.workspace_bytes = ws.size() - 64;
  if (pack && k.pack != nullptr) {
    packed.resize(k.pack_bytes(plan) + 64);
    EXPECT_EQ(k.pack(plan, aligned(packed)), Status::kOk) << k.name;
    call.packed = aligned(packed);
  }
  const int32_t units = k.tiles != nullptr ? k.tiles(call) : 1;
  const int32_t parts = tiles < units ? tiles : units;
  for (int32_t p = 0; p < parts; ++p) {
    call.tile_begin = static_cast<int32_t>(int64_t{units} * p / parts);
    call.tile_end = static_cast<int32_t>(int64_t{units} * (p + 1) / parts);
    EXPECT_EQ(k.run(call), Status::kOk) << k.name;
  }
  return y;
}

// Bitwise equal, except that any NaN matches any NaN (the sign and payload of a NaN made from
// two NaNs depend on operand order, which no C++ source fixes).
bool same(const HostTensor& a, const HostTensor& b, std::string* where) {
  const int64_t n = a.view().elements();
  for (int64_t k = 0; k < n; ++k) {
    const float u = const_cast<HostTensor&>(a).flat<float>(k);
    const float v = const_cast<HostTensor&>(b).flat<float>(k);
    if (std::isnan(u) && std::isnan(v)) continue;
    if (std::memcmp(&u, &v, sizeof u) != 0) {
      char text[96];
      std::snprintf(text, sizeof text, "element %lld: %a (reference) vs %a",
                    static_cast<long long>(k), static_cast<double>(u), static_cast<double>(v));
      *where = text;
      return false;
    }
  }
  if (!a.canaries_intact() || !b.canaries_intact()) {
    *where = "a write outside the output elements";
    return false;
  }
  return true;
}

void check_op(OpType op, bool transposed, int cases, bool non_finite) {
  const std::vector<const KernelEntry*> ports = float_ports(op);
  if (ports.empty()) GTEST_SKIP() << "no float port of " << op_type_name(op) << " runs here";
  const KernelEntry& ref = test::reference_entry(op, KernelDomain::kF32);
  test::Rng rng(transposed ? 7311 : 7310);
  for (int i = 0; i < cases; ++i) {
    const int max_c = rng.chance(0.3) ? 70 : 17;
    const ConvShape s =
        transposed ? test::random_tconv_shape(rng, max_c) : test::random_conv_shape(rng, max_c);
    SCOPED_TRACE(s.describe());
    Case c;
    make_case(rng, s, non_finite, &c);
    const HostTensor want = run(ref, c, false, 1);
    for (const KernelEntry* k : ports) {
      for (const bool pack : {false, true}) {
        const int32_t tiles = pack ? rng.uniform(2, 5) : 1;
        const HostTensor got = run(*k, c, pack, tiles);
        std::string where;
        ASSERT_TRUE(same(want, got, &where))
            << k->name << (pack ? " packed, " : " ") << tiles << " tile(s): " << where;
      }
    }
  }
}

TEST(ConvF32PortsTest, Conv2dMatchesReferenceBitForBit) {
  check_op(OpType::kConv2d, false, 400, false);
}
TEST(ConvF32PortsTest, TConv2dMatchesReferenceBitForBit) {
  check_op(OpType::kTConv2d, true, 300, false);
}
TEST(ConvF32PortsTest, NonFiniteInputsGiveTheReferenceResults) {
  check_op(OpType::kConv2d, false, 60, true);
}

}  // namespace
}  // namespace deeptam
