// ARM port kernels (ports/arm) against the reference kernels, byte for byte (docs/style.md 2.7).
// Walks default_kernels() for conv2d / tconv2d / fc s8 and runs every ARM entry this CPU
// executes, with and without the init-time pack step; the others are printed by name as
// "[ NOT RUN  ]" (not gtest's SKIPPED marker, which ctest would read as a skip of the whole
// test). On x86 hosts the test only checks that no ARM entry is compiled in. Each run gets a
// workspace of exactly workspace() bytes filled with 0xA5 and followed by canaries, and the
// output must equal the reference's, gaps between pixels included. The kernel the planner would
// choose is asserted against the CPU: a forked probe executes SDOT (NEON on armv7), so under
// `qemu -cpu max` the neon_dot entry must win and under `-cpu cortex-a53` the plain neon one.
#include <gtest/gtest.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/ops.h"
#include "lib/kernels/reference_kernels.h"
#include "support/conv_case.h"
#include "support/kernel_test_util.h"
#include "support/naive_conv.h"
#include "support/quant_helpers.h"

namespace deeptam {
namespace {

using test::ConvS8Case;
using test::ConvShape;
using test::HostTensor;

bool is_arm(Isa isa) { return isa == Isa::kNeon || isa == Isa::kNeonDot; }

// ARM entries of (op, s8) in the default table, in preference order.
std::vector<const KernelEntry*> arm_entries(OpType op) {
  std::vector<const KernelEntry*> out;
  const KernelList& list = default_kernels().list(op, KernelDomain::kS8);
  for (int32_t i = 0; i < list.count; ++i) {
    if (is_arm(list.entries[i].isa)) out.push_back(&list.entries[i]);
  }
  return out;
}

// The entries this CPU runs; prints the skipped ones once per op.
std::vector<const KernelEntry*> runnable_arm_entries(OpType op) {
  std::vector<const KernelEntry*> out;
  for (const KernelEntry* e : arm_entries(op)) {
    if (host_isa().contains(e->isa)) {
      out.push_back(e);
    } else {
      std::printf("[ NOT RUN  ] %s: this CPU lacks %s\n", e->name, isa_name(e->isa));
    }
  }
  return out;
}

// The tensors of one s8 conv-family call; CallBuilder views point into them.
struct S8Call {
  HostTensor x, w, b, rq, y_ref, y;
  test::CallBuilder cb;  // output 0 is y; the reference writes y_ref through ref_call()
  KernelCall ref_call() const {
    KernelCall c = cb.call();
    c.outputs = &y_ref.view();
    return c;
  }
};

void build_conv_call(const ConvS8Case& c, S8Call* t) {
  const ConvShape& s = c.shape;
  t->x = HostTensor(c.x_dtype, s.n, s.in_h, s.in_w, s.in_c, c.x_pixel_stride);
  if (c.zp_per_channel) {
    t->x.set_quant(std::vector<float>(static_cast<size_t>(s.in_c), 0.02f), c.zp_in, 3);
  } else {
    t->x.set_quant(0.02f, c.zp_in[0]);
  }
  for (size_t k = 0; k < c.x.size(); ++k) {
    if (c.x_dtype == DType::kU8) {
      t->x.flat<uint8_t>(static_cast<int64_t>(k)) = static_cast<uint8_t>(c.x[k]);
    } else {
      t->x.flat<int8_t>(static_cast<int64_t>(k)) = static_cast<int8_t>(c.x[k]);
    }
  }
  t->w = HostTensor(DType::kS8, s.out_c, s.k_h, s.k_w, s.in_c);
  for (size_t k = 0; k < c.w.size(); ++k)
    t->w.flat<int8_t>(static_cast<int64_t>(k)) = static_cast<int8_t>(c.w[k]);
  t->b = HostTensor(DType::kS32, 1, 1, 1, s.out_c);
  t->b.assign<int32_t>(std::vector<int32_t>(c.bias.begin(), c.bias.end()));
  t->rq = HostTensor(DType::kS32, 1, 1, s.out_c, 4);
  t->rq.assign<int32_t>(c.requant);
  t->y_ref = HostTensor(DType::kS8, s.n, s.out_h, s.out_w, s.out_c, c.y_pixel_stride);
  t->y_ref.set_quant(0.05f, c.zp_out);
  t->y = HostTensor(DType::kS8, s.n, s.out_h, s.out_w, s.out_c, c.y_pixel_stride);
  t->y.set_quant(0.05f, c.zp_out);
  t->cb = test::CallBuilder();
  t->cb.in(t->x).in(t->w).in(t->b).in(t->rq).out(t->y);
  t->cb.attr(attr::kStrideH, s.s_h).attr(attr::kStrideW, s.s_w);
  t->cb.attr(attr::kPadTop, s.pad_top).attr(attr::kPadBottom, s.pad_bottom);
  t->cb.attr(attr::kPadLeft, s.pad_left).attr(attr::kPadRight, s.pad_right);
  t->cb.attr(attr::kActivation, static_cast<int32_t>(c.activation));
  t->cb.attr_float(attr::kAlphaBits, 0.1f);
}

// Runs `k` on t->cb with an exact-size 0xA5 workspace and checks the canaries around it. With
// `use_pack` (and an entry that has the init-time pack step) the weights are first packed as
// Engine::init does it, from a planning call that keeps only the constants, into a guarded
// buffer of exactly pack_bytes() that run() must leave untouched; otherwise run() packs into
// its own workspace.
void run_port(const KernelEntry& k, const S8Call& t, bool use_pack) {
  std::vector<TensorView> pi, po;
  const KernelCall plan = t.cb.plan_call(&pi, &po);
  ASSERT_TRUE(k.supports(plan)) << k.name;
  const size_t ws = k.workspace(plan);
  constexpr size_t kGuard = 64;
  auto aligned = [](std::vector<uint8_t>* v) {
    const uintptr_t raw = reinterpret_cast<uintptr_t>(v->data()) + kGuard;
    return reinterpret_cast<uint8_t*>((raw + 63) & ~uintptr_t{63});
  };
  std::vector<uint8_t> buf(ws + 3 * kGuard, HostTensor::kCanary);
  uint8_t* base = aligned(&buf);
  KernelCall call = t.cb.call();
  std::vector<uint8_t> pbuf, packed_copy;
  size_t pb = 0;
  uint8_t* packed = nullptr;
  if (use_pack && k.pack_bytes != nullptr && k.pack != nullptr) {
    std::vector<TensorView> ci, co;
    const KernelCall init = t.cb.plan_call(&ci, &co, {1, 2, 3});
    pb = k.pack_bytes(init);
    ASSERT_EQ(pb, k.pack_bytes(plan)) << k.name << ": pack_bytes() depends on data";
    pbuf.assign(pb + 3 * kGuard, HostTensor::kCanary);
    packed = aligned(&pbuf);
    ASSERT_EQ(k.pack(init, packed), Status::kOk) << k.name;
    for (size_t i = 0; i < kGuard; ++i) {
      ASSERT_EQ(packed[pb + i], HostTensor::kCanary) << k.name << " packed past pack_bytes()";
    }
    packed_copy.assign(packed, packed + pb);
    call.packed = packed;
  }
  call.workspace = ws > 0 ? base : nullptr;
  call.workspace_bytes = ws;
  ASSERT_EQ(k.run(call), Status::kOk) << k.name;
  for (uint8_t* p = buf.data(); p < base; ++p) ASSERT_EQ(*p, HostTensor::kCanary) << "before ws";
  for (size_t i = 0; i < kGuard; ++i) {
    ASSERT_EQ(base[ws + i], HostTensor::kCanary) << k.name << " wrote past its workspace";
  }
  if (packed != nullptr) {
    ASSERT_EQ(std::memcmp(packed, packed_copy.data(), pb), 0) << k.name << " wrote packed data";
  }
}

// Reference vs `k`: identical output spans (gaps included), canaries intact.
void expect_same_as_reference(const KernelEntry& ref, const KernelEntry& k, S8Call* t,
                              const std::string& what, bool use_pack) {
  SCOPED_TRACE(what + (use_pack ? " (init-time pack)" : " (packed in run)"));
  ASSERT_TRUE(ref.supports(t->ref_call()));
  ASSERT_EQ(ref.run(t->ref_call()), Status::kOk);
  run_port(k, *t, use_pack);
  if (::testing::Test::HasFatalFailure()) return;
  const size_t n = t->y.view().span_bytes();
  ASSERT_EQ(n, t->y_ref.view().span_bytes());
  if (std::memcmp(t->y.view().data, t->y_ref.view().data, n) != 0) {
    const auto* a = static_cast<const int8_t*>(t->y_ref.view().data);
    const auto* b = static_cast<const int8_t*>(t->y.view().data);
    size_t i = 0;
    while (a[i] == b[i]) ++i;
    ADD_FAILURE() << k.name << " differs from " << ref.name << " at byte " << i << ": expected "
                  << int{a[i]} << " got " << int{b[i]};
  }
  EXPECT_TRUE(t->y.canaries_intact()) << k.name << " wrote outside its output elements";
}

const int32_t kEdgeChannels[] = {1, 3, 7, 8, 9, 15, 16, 17, 31, 32, 33};

// conv2d cases: random shapes, a channel sweep at SIMD width +-1, and
// DeepTAM-sized layers.
std::vector<ConvShape> conv_shapes(test::Rng& rng) {
  std::vector<ConvShape> shapes;
  for (int i = 0; i < test::iterations(150); ++i) {
    shapes.push_back(test::random_conv_shape(rng, 33));
  }
  for (int i = 0; i < test::iterations(100); ++i) {  // 16-lane and 64-byte edges
    ConvShape s = test::random_conv_shape(rng, 33);
    s.in_c = rng.pick(std::vector<int32_t>{15, 16, 17, 47, 48, 49, 63, 64, 65});
    s.out_c = rng.pick(std::vector<int32_t>{15, 16, 17, 47, 48, 49, 63, 64, 65});
    shapes.push_back(s);
  }
  for (int32_t ci : kEdgeChannels) {
    for (int32_t co : kEdgeChannels) {
      ConvShape s = test::random_conv_shape(rng, 1);
      s.in_c = ci;
      s.out_c = co;
      shapes.push_back(s);
    }
  }
  for (int i = 0; i < test::iterations(80); ++i) {  // 1-4 output channels (conv2d_s8_cout4_neon)
    ConvShape s = test::random_conv_shape(rng, 33);
    s.out_c = rng.uniform(1, 4);
    shapes.push_back(s);
  }
  struct Geo {
    int kh, kw, sh, sw, h, w, cin, cout;
  };
  for (const Geo g : {Geo{3, 1, 2, 1, 16, 6, 32, 64}, Geo{1, 3, 1, 2, 8, 15, 64, 96},
                      Geo{3, 1, 1, 1, 5, 9, 96, 128}, Geo{1, 1, 1, 1, 3, 7, 256, 33},
                      Geo{5, 5, 4, 4, 13, 11, 14, 31}, Geo{3, 3, 1, 1, 4, 5, 100, 24},
                      Geo{9, 9, 1, 1, 3, 2, 5, 17}, Geo{3, 3, 1, 1, 9, 13, 24, 1},
                      Geo{3, 3, 1, 1, 5, 6, 24, 4}, Geo{3, 3, 1, 1, 7, 5, 48, 3},
                      Geo{3, 3, 2, 3, 11, 17, 7, 2}, Geo{5, 1, 4, 1, 17, 9, 2, 1}}) {
    ConvShape s;
    s.k_h = g.kh;
    s.k_w = g.kw;
    s.s_h = g.sh;
    s.s_w = g.sw;
    s.in_h = g.h;
    s.in_w = g.w;
    s.in_c = g.cin;
    s.out_c = g.cout;
    test::tf_same_padding(s.in_h, s.k_h, s.s_h, &s.out_h, &s.pad_top, &s.pad_bottom);
    test::tf_same_padding(s.in_w, s.k_w, s.s_w, &s.out_w, &s.pad_left, &s.pad_right);
    shapes.push_back(s);
  }
  return shapes;
}

TEST(ArmKernelsTest, Conv2dS8MatchesReference) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& ref = test::reference_entry(OpType::kConv2d, KernelDomain::kS8);
  const std::vector<const KernelEntry*> entries = runnable_arm_entries(OpType::kConv2d);
  if (entries.empty()) GTEST_SKIP() << "no ARM conv2d_s8 kernel runs here";
  const std::vector<ConvShape> shapes = conv_shapes(rng);
  int ran = 0, expected = 0;
  for (size_t i = 0; i < shapes.size(); ++i) {
    const ConvS8Case c = test::random_conv_s8_case(rng, shapes[i]);
    for (const KernelEntry* k : entries) {
      // conv2d_s8_cout4_* / _cout2_* take 1-4 / 1-2 output channels only; every other entry
      // takes every case.
      const bool limited = (std::strstr(k->name, "_cout4_") != nullptr && shapes[i].out_c > 4) ||
                           (std::strstr(k->name, "_cout2_") != nullptr && shapes[i].out_c > 2);
      expected += limited ? 0 : 1;
      for (const bool use_pack : {false, true}) {
        S8Call t;  // fresh outputs per run
        build_conv_call(c, &t);
        std::vector<TensorView> pi, po;
        if (!k->supports(t.cb.plan_call(&pi, &po))) continue;
        expect_same_as_reference(ref, *k, &t, std::to_string(i) + ": " + c.describe(), use_pack);
        ran += use_pack ? 0 : 1;
        if (::testing::Test::HasFatalFailure()) return;
      }
    }
  }
  std::printf("conv2d_s8: %d kernel runs on %zu cases\n", ran, shapes.size());
  EXPECT_EQ(ran, expected);  // every entry takes every case its contract covers
}

// tconv2d cases: random shapes (incl. the DeepTAM k4 s2 crop 1 case), a channel
// sweep, strides larger than the kernel, and DeepTAM-sized layers.
std::vector<ConvShape> tconv_shapes(test::Rng& rng) {
  std::vector<ConvShape> shapes;
  for (int i = 0; i < test::iterations(150); ++i) {
    shapes.push_back(test::random_tconv_shape(rng, 33));
  }
  for (int i = 0; i < test::iterations(60); ++i) {  // 16-lane and 64-byte edges
    ConvShape s = test::random_tconv_shape(rng, 33);
    s.in_c = rng.pick(std::vector<int32_t>{15, 16, 17, 47, 48, 49, 63, 64, 65});
    s.out_c = rng.pick(std::vector<int32_t>{15, 16, 17, 47, 48, 49, 63, 64, 65});
    shapes.push_back(s);
  }
  for (int32_t ci : kEdgeChannels) {
    for (int32_t co : kEdgeChannels) {
      ConvShape s = test::random_tconv_shape(rng, 1);
      s.in_c = ci;
      s.out_c = co;
      shapes.push_back(s);
    }
  }
  struct Geo {
    int k, s, pad, h, w, cin, cout, extra;
  };
  for (const Geo g : {Geo{4, 2, 1, 6, 8, 64, 32, 0}, Geo{4, 2, 1, 3, 5, 128, 64, 0},
                      Geo{2, 4, 1, 3, 3, 17, 9, 2}, Geo{1, 2, 0, 4, 4, 16, 16, -1},
                      Geo{5, 1, 4, 3, 4, 33, 15, 1}, Geo{3, 3, 2, 2, 2, 8, 7, 3}}) {
    ConvShape s;
    s.transposed = true;
    s.k_h = s.k_w = g.k;
    s.s_h = s.s_w = g.s;
    s.pad_top = s.pad_left = g.pad;
    s.in_h = g.h;
    s.in_w = g.w;
    s.in_c = g.cin;
    s.out_c = g.cout;
    s.out_h = g.s * g.h + g.extra;
    s.out_w = g.s * g.w + g.extra;
    shapes.push_back(s);
  }
  return shapes;
}

// Runs every runnable ARM entry of `op` against the reference on `shapes`.
void check_op_on_shapes(OpType op, const std::vector<ConvShape>& shapes, test::Rng& rng) {
  const KernelEntry& ref = test::reference_entry(op, KernelDomain::kS8);
  const std::vector<const KernelEntry*> entries = runnable_arm_entries(op);
  if (entries.empty()) GTEST_SKIP() << "no ARM " << op_type_name(op) << " s8 kernel runs here";
  int ran = 0;
  for (size_t i = 0; i < shapes.size(); ++i) {
    const ConvS8Case c = test::random_conv_s8_case(rng, shapes[i]);
    for (const KernelEntry* k : entries) {
      for (const bool use_pack : {false, true}) {
        S8Call t;
        build_conv_call(c, &t);
        std::vector<TensorView> pi, po;
        if (!k->supports(t.cb.plan_call(&pi, &po))) continue;
        expect_same_as_reference(ref, *k, &t, std::to_string(i) + ": " + c.describe(), use_pack);
        ran += use_pack ? 0 : 1;
        if (::testing::Test::HasFatalFailure()) return;
      }
    }
  }
  std::printf("%s s8: %d kernel runs on %zu cases\n", op_type_name(op), ran, shapes.size());
  EXPECT_GE(ran, static_cast<int>(shapes.size() * entries.size()));  // all cases are accepted
}

TEST(ArmKernelsTest, TConv2dS8MatchesReference) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  check_op_on_shapes(OpType::kTConv2d, tconv_shapes(rng), rng);
}

// fc: a conv2d case whose kernel covers the whole input (OHWI weights are
// [Nout, Nin] in NHWC flatten order) supplies values, zero points, multipliers
// and pixel strides; the flatten order is random.
void build_fc_call(const ConvS8Case& c, FlattenOrder order, S8Call* t) {
  build_conv_call(c, t);
  const ConvShape& s = c.shape;
  const int32_t nin = s.in_h * s.in_w * s.in_c;
  HostTensor w(DType::kS8, s.out_c, 1, 1, nin);
  for (size_t k = 0; k < c.w.size(); ++k)
    w.flat<int8_t>(static_cast<int64_t>(k)) = static_cast<int8_t>(c.w[k]);
  t->w = std::move(w);
  t->cb = test::CallBuilder();
  t->cb.in(t->x).in(t->w).in(t->b).in(t->rq).out(t->y);
  t->cb.attr(attr::kFlattenOrder, static_cast<int32_t>(order));
  t->cb.attr(attr::kFcActivation, static_cast<int32_t>(c.activation));
  t->cb.attr_float(attr::kFcAlphaBits, 0.1f);
}

TEST(ArmKernelsTest, FcS8MatchesReference) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& ref = test::reference_entry(OpType::kFullyConnected, KernelDomain::kS8);
  const std::vector<const KernelEntry*> entries = runnable_arm_entries(OpType::kFullyConnected);
  if (entries.empty()) GTEST_SKIP() << "no ARM fc_s8 kernel runs here";
  const std::vector<int32_t> kOut = {1, 3, 4, 5, 7, 8, 9, 15, 16, 17, 33, 100};
  int ran = 0, cases = 0;
  for (int i = 0; i < test::iterations(200); ++i) {
    ConvShape s;
    s.n = rng.chance(0.2) ? 2 : 1;
    s.in_h = rng.size(9);
    s.in_w = rng.size(9);
    s.in_c = rng.pick(std::vector<int32_t>(std::begin(kEdgeChannels), std::end(kEdgeChannels)));
    if (i % 20 == 0) {  // DeepTAM motion_fc1-like width
      s.in_h = 8;
      s.in_w = 6;
      s.in_c = 64 + rng.uniform(-1, 1);
    }
    s.out_c = rng.pick(kOut);
    s.k_h = s.in_h;
    s.k_w = s.in_w;
    s.out_h = s.out_w = 1;
    const ConvS8Case c = test::random_conv_s8_case(rng, s);
    const FlattenOrder order = rng.chance(0.5) ? FlattenOrder::kNhwc : FlattenOrder::kChannelMajor;
    ++cases;
    for (const KernelEntry* k : entries) {
      S8Call t;
      build_fc_call(c, order, &t);
      std::vector<TensorView> pi, po;
      if (!k->supports(t.cb.plan_call(&pi, &po))) continue;
      expect_same_as_reference(ref, *k, &t, std::to_string(i) + ": fc " + c.describe(), false);
      ++ran;
      if (::testing::Test::HasFatalFailure()) return;
    }
  }
  std::printf("fc s8: %d kernel runs on %d cases\n", ran, cases);
  EXPECT_GE(ran, cases * static_cast<int>(entries.size()));
}

// Inputs all -128 / all 127 with zero points at both ends, weights at the range
// ends, and multipliers with shifts -31 and 30 on every entry (9 output channels, and 1 and 3 for
// the few-output-channel kernels).
TEST(ArmKernelsTest, Conv2dS8Extremes) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  const KernelEntry& ref = test::reference_entry(OpType::kConv2d, KernelDomain::kS8);
  const std::vector<const KernelEntry*> entries = runnable_arm_entries(OpType::kConv2d);
  if (entries.empty()) GTEST_SKIP() << "no ARM conv2d_s8 kernel runs here";
  for (const int32_t xv : {-128, 127}) {
    for (const int32_t zp : {-128, 127}) {
      for (const int32_t wv : {-128, -127, 127}) {
        ConvShape s;
        s.in_h = 5;
        s.in_w = 6;
        s.in_c = 17;
        s.out_c = wv == -127 ? 3 : (wv == 127 ? 9 : 1);  // 1, 3: the few-output-channel kernels
        s.k_h = 3;
        s.k_w = 3;
        s.s_h = 2;
        s.s_w = 1;
        s.pad_top = 2;
        s.pad_bottom = 1;
        s.pad_left = 0;
        s.pad_right = 2;
        s.out_h = (s.in_h + 3 - 3) / 2 + 1;
        s.out_w = s.in_w + 2 - 3 + 1;
        ConvS8Case c = test::random_conv_s8_case(rng, s);
        c.x_dtype = DType::kS8;
        c.zp_per_channel = false;
        c.zp_in.assign(static_cast<size_t>(s.in_c), zp);
        std::fill(c.x.begin(), c.x.end(), xv);
        std::fill(c.w.begin(), c.w.end(), wv);
        for (int o = 0; o < s.out_c; ++o) {
          const size_t r = static_cast<size_t>(4 * o);
          c.requant[r] = o % 2 ? std::numeric_limits<int32_t>::max() : (1 << 30);
          c.requant[r + 1] = o % 3 == 0 ? -31 : (o % 3 == 1 ? 30 : 0);
          c.requant[r + 2] = o % 2 ? (1 << 30) : std::numeric_limits<int32_t>::max();
          c.requant[r + 3] = o % 3 == 2 ? -31 : 30;
          c.bias[static_cast<size_t>(o)] = (o % 2 ? 1 : -1) * int64_t{o} * 100000;
        }
        for (const KernelEntry* k : entries) {
          if (s.out_c > 2 && std::strstr(k->name, "_cout2_") != nullptr) continue;
          if (s.out_c > 4 && std::strstr(k->name, "_cout4_") != nullptr) continue;
          for (const bool use_pack : {false, true}) {
            S8Call t;
            build_conv_call(c, &t);
            expect_same_as_reference(ref, *k, &t, c.describe(), use_pack);
            if (::testing::Test::HasFatalFailure()) return;
          }
        }
      }
    }
  }
}

#if defined(__aarch64__)
void sdot_probe() { __asm__ volatile(".inst 0x4e809400" ::: "v0"); }  // sdot v0.4s, v0.16b, v0.16b
void neon_probe() { __asm__ volatile(".inst 0x4e208400" ::: "v0"); }  // add v0.16b, v0.16b, v0.16b
#elif defined(__arm__)
void neon_probe() { __asm__ volatile(".fpu neon\n\tvadd.i8 q0, q0, q0" ::: "d0", "d1"); }
#endif

#if defined(__aarch64__) || defined(__arm__)
// True when `probe` runs to completion in a child process (no SIGILL).
bool cpu_executes(void (*probe)()) {
  const pid_t pid = fork();
  if (pid == 0) {
    probe();
    _exit(0);
  }
  int status = 0;
  if (pid < 0 || waitpid(pid, &status, 0) != pid) return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}
#endif

// The planner's rule: the first entry allowed on this CPU whose supports()
// accepts the call.
const char* chosen(OpType op, const KernelCall& plan) {
  const KernelList& list = default_kernels().list(op, KernelDomain::kS8);
  for (int32_t i = 0; i < list.count; ++i) {
    const KernelEntry& e = list.entries[i];
    if ((e.isa == Isa::kReference || host_isa().contains(e.isa)) && e.supports(plan)) return e.name;
  }
  return "none";
}

TEST(ArmKernelsTest, ChosenKernelMatchesCpu) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  test::Rng rng(seed);
  // DeepTAM-like layers, s8 per tensor: a 3x1 s2 conv, a k4 s2 tconv and an fc.
  ConvShape conv;
  conv.in_h = 16;
  conv.in_w = 12;
  conv.in_c = 32;
  conv.out_c = 64;
  conv.k_h = 3;
  conv.s_h = 2;
  test::tf_same_padding(conv.in_h, conv.k_h, conv.s_h, &conv.out_h, &conv.pad_top,
                        &conv.pad_bottom);
  test::tf_same_padding(conv.in_w, conv.k_w, conv.s_w, &conv.out_w, &conv.pad_left,
                        &conv.pad_right);
  ConvShape tconv;
  tconv.transposed = true;
  tconv.in_h = 6;
  tconv.in_w = 8;
  tconv.in_c = 64;
  tconv.out_c = 32;
  tconv.k_h = tconv.k_w = 4;
  tconv.s_h = tconv.s_w = 2;
  tconv.pad_top = tconv.pad_left = 1;
  tconv.out_h = 12;
  tconv.out_w = 16;
  ConvShape fc;
  fc.in_h = fc.k_h = 8;
  fc.in_w = fc.k_w = 6;
  fc.in_c = 64;
  fc.out_c = 256;
  struct Op {
    OpType op;
    ConvShape shape;
    const char* stem;
  };
  for (const Op& op :
       {Op{OpType::kConv2d, conv, "conv2d_s8_"}, Op{OpType::kTConv2d, tconv, "tconv2d_s8_"},
        Op{OpType::kFullyConnected, fc, "fc_s8_"}}) {
    ConvS8Case c = test::random_conv_s8_case(rng, op.shape);
    c.x_dtype = DType::kS8;
    c.zp_per_channel = false;
    c.zp_in.assign(static_cast<size_t>(op.shape.in_c), 3);
    S8Call t;
    if (op.op == OpType::kFullyConnected) {
      build_fc_call(c, FlattenOrder::kChannelMajor, &t);
    } else {
      build_conv_call(c, &t);
    }
    std::vector<TensorView> pi, po;
    const std::string name = chosen(op.op, t.cb.plan_call(&pi, &po));
    std::printf("%s kernel chosen on this CPU: %s (host isa bits 0x%x)\n", op_type_name(op.op),
                name.c_str(), host_isa().bits());
    const std::string stem = op.stem;
#if defined(__aarch64__)
    const bool dot = cpu_executes(sdot_probe);
    ASSERT_TRUE(cpu_executes(neon_probe));
    EXPECT_TRUE(host_isa().contains(Isa::kNeon));
    EXPECT_EQ(host_isa().contains(Isa::kNeonDot), dot) << "HWCAP_ASIMDDP disagrees with the CPU";
    EXPECT_EQ(name, stem + (dot ? "neon_dot" : "neon"));
#elif defined(__arm__)
    const bool neon = cpu_executes(neon_probe);
    EXPECT_EQ(host_isa().contains(Isa::kNeon), neon) << "HWCAP_NEON disagrees with the CPU";
    EXPECT_FALSE(host_isa().contains(Isa::kNeonDot));
    EXPECT_EQ(name, stem + (neon ? "neon" : "reference"));
#else
    EXPECT_TRUE(arm_entries(op.op).empty()) << "ARM kernels compiled into a non-ARM build";
    EXPECT_FALSE(host_isa().contains(Isa::kNeon));
    EXPECT_FALSE(host_isa().contains(Isa::kNeonDot));
    std::printf("[ NOT RUN  ] ARM kernel choice: not an ARM build\n");
#endif
  }
}

}  // namespace
}  // namespace deeptam
