// Every port entry of the default table for conv2d / tconv2d / fc s8 against the reference
// kernel, byte for byte (memcmp of the whole output buffer, gaps and tail canaries included), on
// random shapes (docs/style.md 2.7), with workspace canaries; and an engine-level check that a
// DeepTAM-shaped int8 graph gives identical bytes with the reference forced and with the default
// kernel choice. Entries the host cannot run are printed by name as "[ NOT RUN  ]" (not gtest's
// SKIPPED marker, which ctest reads as a skip of the whole test); a test none of whose entries
// runs here is skipped. Every entry with a pack hook is
// also run with init-time packed constants (packed from the planning call, activations null, as
// Engine::init does) and must give the same bytes as its direct (pack-into-workspace) call; the
// engine-level test forces each x86 path in turn and compares packed vs unpacked tables too.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/engine.h"
#include "deeptam/model.h"
#include "deeptam/ops.h"
#include "support/conv_case.h"
#include "support/kernel_test_util.h"
#include "support/model_fixtures.h"
#include "support/naive_conv.h"
#include "support/quant_helpers.h"

namespace deeptam {
namespace {

using test::ConvS8Case;
using test::ConvShape;
using test::HostTensor;

constexpr uint8_t kWsCanary = 0x5A;
constexpr size_t kWsGuard = 64;

// Port entries (non-reference) of (op, s8) that this host runs; the others are printed.
std::vector<const KernelEntry*> port_entries(OpType op) {
  return test::runnable_ports(default_kernels().list(op, KernelDomain::kS8));
}

// Declares `var`, the ports of `op` this host runs; when there are none, returns from the enclosing
// function with a gtest skip (nothing at all can be compared here).
#define DEEPTAM_PORTS_OR_SKIP(var, op)                          \
  const std::vector<const KernelEntry*> var = port_entries(op); \
  if (var.empty()) GTEST_SKIP() << "no x86 port of " << op_type_name(op) << " s8 runs here"

struct Workspace {
  std::vector<uint8_t> bytes;
  size_t size = 0;
  explicit Workspace(size_t n) : bytes(n + 2 * kWsGuard + 64, kWsCanary), size(n) {}
  uint8_t* data() {
    const uintptr_t p = reinterpret_cast<uintptr_t>(bytes.data()) + kWsGuard;
    return reinterpret_cast<uint8_t*>((p + 63) & ~uintptr_t{63});
  }
  bool guards_intact() {
    const uint8_t* d = data();
    for (const uint8_t* p = bytes.data(); p < d; ++p)
      if (*p != kWsCanary) return false;
    for (const uint8_t* p = d + size; p < bytes.data() + bytes.size(); ++p)
      if (*p != kWsCanary) return false;
    return true;
  }
};

// Runs `k` with a canary-guarded workspace of exactly workspace(plan) bytes; the planning query
// sees null activation pointers. With `use_pack` (k has a pack hook) the constants are packed
// first from the planning call into a canary-guarded buffer of pack_bytes(plan) bytes and passed
// as call.packed; otherwise call.packed is null and the kernel packs into its workspace.
void run_entry(const KernelEntry& k, const test::CallBuilder& cb, bool expect_supported,
               bool use_pack = false) {
  std::vector<TensorView> pi, po;
  const KernelCall plan = cb.plan_call(&pi, &po, {1, 2, 3});
  const bool sup = k.supports(plan);
  if (expect_supported) ASSERT_TRUE(sup) << k.name;
  ASSERT_EQ(sup, k.supports(cb.call())) << k.name << ": supports() depends on activation data";
  const size_t ws = k.workspace(plan);
  ASSERT_EQ(ws, k.workspace(cb.call())) << k.name;
  Workspace w(ws);
  KernelCall call = cb.call();
  call.workspace = ws > 0 ? w.data() : nullptr;
  call.workspace_bytes = ws;
  const bool packs = use_pack && k.pack_bytes != nullptr && k.pack != nullptr;
  const size_t pb = packs ? k.pack_bytes(plan) : 0;
  if (packs) ASSERT_EQ(pb, k.pack_bytes(cb.call())) << k.name;
  Workspace pk(pb);
  if (packs && pb > 0) {
    ASSERT_EQ(k.pack(plan, pk.data()), Status::kOk) << k.name;
    EXPECT_TRUE(pk.guards_intact()) << k.name << " packed outside pack_bytes()";
    call.packed = pk.data();
  }
  ASSERT_EQ(k.run(call), Status::kOk) << k.name;
  EXPECT_TRUE(w.guards_intact()) << k.name << " wrote outside its workspace";
  if (packs) EXPECT_TRUE(pk.guards_intact()) << k.name << " wrote to its packed constants";
}

struct ConvTensors {
  HostTensor x, w, b, rq, y_ref, y, y_pk;
  test::CallBuilder cb_ref, cb, cb_pk;
};

void build_conv(const ConvS8Case& c, ConvTensors* t) {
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
  t->y = HostTensor(DType::kS8, s.n, s.out_h, s.out_w, s.out_c, c.y_pixel_stride);
  t->y_pk = HostTensor(DType::kS8, s.n, s.out_h, s.out_w, s.out_c, c.y_pixel_stride);
  t->y_ref.set_quant(0.05f, c.zp_out);
  t->y.set_quant(0.05f, c.zp_out);
  t->y_pk.set_quant(0.05f, c.zp_out);
  for (test::CallBuilder* cb : {&t->cb_ref, &t->cb, &t->cb_pk}) {
    cb->in(t->x).in(t->w).in(t->b).in(t->rq).out(
        cb == &t->cb ? t->y : (cb == &t->cb_pk ? t->y_pk : t->y_ref));
    cb->attr(attr::kStrideH, s.s_h).attr(attr::kStrideW, s.s_w);
    cb->attr(attr::kPadTop, s.pad_top).attr(attr::kPadBottom, s.transposed ? 0 : s.pad_bottom);
    cb->attr(attr::kPadLeft, s.pad_left).attr(attr::kPadRight, s.transposed ? 0 : s.pad_right);
    cb->attr(attr::kActivation, static_cast<int32_t>(c.activation))
        .attr_float(attr::kAlphaBits, 0.1f);
  }
}

bool same_bytes(const HostTensor& a, const HostTensor& b) {
  const size_t n = a.view().span_bytes() + 64;  // elements, gaps and the canary tail
  return std::memcmp(a.view().data, b.view().data, n) == 0;
}

// Returns 1 when the case ran on `k`, 0 when k does not support it.
int compare_conv(const KernelEntry& ref, const KernelEntry& k, const ConvS8Case& c) {
  SCOPED_TRACE(c.describe());
  ConvTensors t;
  build_conv(c, &t);
  std::vector<TensorView> pi, po;
  if (!k.supports(t.cb.plan_call(&pi, &po, {1, 2, 3}))) return 0;
  run_entry(ref, t.cb_ref, true);
  run_entry(k, t.cb, true);
  EXPECT_TRUE(same_bytes(t.y_ref, t.y)) << k.name << " differs from " << ref.name;
  if (k.pack != nullptr) {
    run_entry(k, t.cb_pk, true, /*use_pack=*/true);
    EXPECT_TRUE(same_bytes(t.y_ref, t.y_pk)) << k.name << " with packed constants differs";
  }
  if (!same_bytes(t.y_ref, t.y)) {
    int shown = 0;
    for (int64_t e = 0; e < t.y.view().elements() && shown < 5; ++e) {
      const int a = t.y_ref.flat<int8_t>(e), b = t.y.flat<int8_t>(e);
      if (a != b) {
        ADD_FAILURE() << "element " << e << " (channel " << e % c.shape.out_c << ") ref " << a
                      << " got " << b;
        ++shown;
      }
    }
  }
  EXPECT_TRUE(t.y.canaries_intact()) << k.name << " wrote outside its output elements";
  return 1;
}

// Channel counts at SIMD width +-1 for 16-lane blocks and 64-byte rows.
int edge_channels(test::Rng& rng) {
  return rng.pick(std::vector<int>{1, 3, 4, 5, 15, 16, 17, 31, 32, 33, 47, 48, 49, 63, 64, 65});
}

int64_t macs(const ConvShape& s) {
  return int64_t{s.n} * s.out_h * s.out_w * s.out_c * s.k_h * s.k_w * s.in_c;
}

// Kernels for few output channels only (conv2d_s8_cout<N>_*: cout4 on x86 and NEON, cout2 in the
// NEON dot-product table, which this test also runs on ARM): the generic shape tests give them
// shapes with out_c in 1..N, and expect them to decline the others. 0: no such limit.
int32_t cout_limit(const KernelEntry& k) {
  const char* p = std::strstr(k.name, "_cout");
  return p != nullptr && p[5] >= '1' && p[5] <= '9' && p[6] == '_' ? p[5] - '0' : 0;
}

int expected_support(const KernelEntry& k, const ConvShape& s) {
  return cout_limit(k) > 0 && s.out_c > cout_limit(k) ? 0 : 1;
}

ConvShape random_shape(test::Rng& rng, bool transposed, const KernelEntry* k = nullptr) {
  for (;;) {
    ConvShape s = transposed ? test::random_tconv_shape(rng, 33) : test::random_conv_shape(rng, 33);
    if (rng.chance(0.5)) s.in_c = edge_channels(rng);
    if (rng.chance(0.5)) s.out_c = edge_channels(rng);
    if (k != nullptr && cout_limit(*k) > 0) s.out_c = rng.uniform(1, cout_limit(*k));
    if (macs(s) <= 3000000) return s;
  }
}

void conv_family_test(OpType op, bool transposed, int base_iterations) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  const KernelEntry& ref = test::reference_entry(op, KernelDomain::kS8);
  DEEPTAM_PORTS_OR_SKIP(ports, op);
  for (const KernelEntry* k : ports) {
    test::Rng rng(seed);
    int ran = 0;
    const int n = test::iterations(base_iterations);
    for (int i = 0; i < n; ++i) {
      SCOPED_TRACE(i);
      const ConvShape s = random_shape(rng, transposed, k);
      ran += compare_conv(ref, *k, test::random_conv_s8_case(rng, s));
      if (testing::Test::HasFailure()) return;
    }
    std::printf("[ %-8s ] %s: %d of %d random cases supported and byte-identical\n", "CASES",
                k->name, ran, n);
    EXPECT_GT(ran, n / 2) << k->name << " supports too few cases";
  }
}

// The table lists every compiled path; all those this host runs are tested above one by one
// (not only the engine's first choice). Make sure none is missing from the table.
TEST(X86KernelsTest, EveryRunnableX86PathHasConvAndTConvEntries) {
  for (const Isa isa : {Isa::kSse41, Isa::kAvx2, Isa::kAvx512Vnni}) {
    if (!default_kernels().compiled.contains(isa)) {
      std::printf("[ NOT RUN  ] %s (not compiled)\n", isa_name(isa));
      continue;
    }
    for (const OpType op : {OpType::kConv2d, OpType::kTConv2d}) {
      bool found = false;
      for (const KernelEntry* e : port_entries(op)) found = found || e->isa == isa;
      EXPECT_TRUE(found || !host_isa().contains(isa))
          << isa_name(isa) << " has no " << op_type_name(op);
    }
  }
}

TEST(X86KernelsTest, Conv2dS8MatchesReference) { conv_family_test(OpType::kConv2d, false, 1500); }

TEST(X86KernelsTest, TConv2dS8MatchesReference) { conv_family_test(OpType::kTConv2d, true, 800); }

// DeepTAM shapes (quant/deeptam_graphs.cc) at reduced spatial size but real channel counts.
TEST(X86KernelsTest, Conv2dS8DeepTamShapes) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  const KernelEntry& ref = test::reference_entry(OpType::kConv2d, KernelDomain::kS8);
  struct Geo {
    int kh, kw, sh, sw, h, w, cin, cout;
  };
  const Geo geos[] = {
      {3, 1, 1, 1, 12, 10, 14, 24}, {1, 3, 1, 1, 12, 10, 24, 24}, {3, 1, 2, 1, 12, 10, 24, 32},
      {1, 3, 1, 2, 6, 10, 32, 32},  {7, 1, 1, 1, 10, 9, 35, 48},  {1, 7, 1, 1, 10, 9, 48, 48},
      {5, 1, 2, 1, 9, 8, 128, 128}, {1, 5, 1, 2, 5, 8, 128, 128}, {3, 1, 2, 1, 6, 5, 256, 512},
      {1, 3, 1, 1, 3, 5, 512, 512}, {3, 3, 1, 1, 8, 8, 88, 24},   {3, 3, 1, 1, 8, 8, 24, 1},
      {1, 1, 1, 1, 4, 4, 128, 6},   {9, 1, 2, 1, 17, 5, 36, 32},  {5, 5, 4, 4, 17, 13, 14, 32},
      {3, 1, 1, 1, 5, 3, 96, 96},   {3, 3, 1, 1, 7, 9, 24, 4},    {3, 3, 1, 1, 13, 21, 32, 1}};
  DEEPTAM_PORTS_OR_SKIP(ports, OpType::kConv2d);
  for (const KernelEntry* k : ports) {
    test::Rng rng(seed);
    for (const Geo& g : geos) {
      ConvShape s;
      s.in_h = g.h;
      s.in_w = g.w;
      s.in_c = g.cin;
      s.out_c = g.cout;
      s.k_h = g.kh;
      s.k_w = g.kw;
      s.s_h = g.sh;
      s.s_w = g.sw;
      test::tf_same_padding(s.in_h, s.k_h, s.s_h, &s.out_h, &s.pad_top, &s.pad_bottom);
      test::tf_same_padding(s.in_w, s.k_w, s.s_w, &s.out_w, &s.pad_left, &s.pad_right);
      for (int rep = 0; rep < 3; ++rep) {
        EXPECT_EQ(compare_conv(ref, *k, test::random_conv_s8_case(rng, s)), expected_support(*k, s))
            << k->name;
      }
      if (testing::Test::HasFailure()) return;
    }
  }
}

// 1x1 stride-1 unpadded convs, which the VNNI kernel runs as one row of h * w pixels when the
// image is narrow; also wide images (not flattened), batch 2 and channel-slice views in and out.
TEST(X86KernelsTest, Conv2dS8PointwiseShapes) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  const KernelEntry& ref = test::reference_entry(OpType::kConv2d, KernelDomain::kS8);
  DEEPTAM_PORTS_OR_SKIP(ports, OpType::kConv2d);
  for (const KernelEntry* k : ports) {
    test::Rng rng(seed);
    for (int i = 0; i < test::iterations(120); ++i) {
      SCOPED_TRACE(i);
      ConvShape s;
      s.n = rng.chance(0.25) ? 2 : 1;
      s.in_h = rng.uniform(1, 70);
      s.in_w = rng.chance(0.2) ? rng.uniform(60, 80) : rng.uniform(1, 9);
      s.in_c = rng.chance(0.5) ? edge_channels(rng) : rng.uniform(1, 40);
      s.out_c = rng.chance(0.5) ? edge_channels(rng) : rng.uniform(1, 40);
      s.k_h = s.k_w = 1;
      s.out_h = s.in_h;
      s.out_w = s.in_w;
      EXPECT_EQ(compare_conv(ref, *k, test::random_conv_s8_case(rng, s)), expected_support(*k, s))
          << k->name;
      if (testing::Test::HasFailure()) return;
    }
  }
}

// Rows wide enough for the VNNI kernel's vectorized row conversion (16 pixels of 1 or 2
// channels per vector, dense rows in 64-byte runs), with 1-4 input channels, strides up to 4
// (the motion net's 5x1 stride-4 flow conv) and SAME padding; the tail pixels of a row take the
// per-pixel path.
TEST(X86KernelsTest, Conv2dS8WideRowsFewChannels) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  const KernelEntry& ref = test::reference_entry(OpType::kConv2d, KernelDomain::kS8);
  DEEPTAM_PORTS_OR_SKIP(ports, OpType::kConv2d);
  for (const KernelEntry* k : ports) {
    test::Rng rng(seed);
    for (int i = 0; i < test::iterations(120); ++i) {
      SCOPED_TRACE(i);
      ConvShape s;
      s.n = rng.chance(0.2) ? 2 : 1;
      s.in_h = rng.uniform(1, 12);
      s.in_w = rng.uniform(14, 70);
      s.in_c = rng.uniform(1, 4);
      s.out_c = rng.pick(std::vector<int>{1, 6, 16, 17, 24, 32});
      s.k_h = rng.uniform(1, 5);
      s.k_w = rng.uniform(1, 5);
      s.s_h = rng.uniform(1, 4);
      s.s_w = rng.uniform(1, 4);
      test::tf_same_padding(s.in_h, s.k_h, s.s_h, &s.out_h, &s.pad_top, &s.pad_bottom);
      test::tf_same_padding(s.in_w, s.k_w, s.s_w, &s.out_w, &s.pad_left, &s.pad_right);
      EXPECT_EQ(compare_conv(ref, *k, test::random_conv_s8_case(rng, s)), expected_support(*k, s))
          << k->name;
      if (testing::Test::HasFailure()) return;
    }
  }
}

// 1-4 output channels (the prediction heads refine1/conv2 24 -> 1, predict_flow3/conv2 24 -> 4),
// which conv2d_s8_cout4_* takes: odd sizes, every kh x kw up to 5 x 5 with strides 1-4 (the
// padded run tail and the tail pixel group), SAME and VALID, batch 2, dense and strided outputs;
// every port of the table must match the reference.
TEST(X86KernelsTest, Conv2dS8FewOutputChannels) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  const KernelEntry& ref = test::reference_entry(OpType::kConv2d, KernelDomain::kS8);
  DEEPTAM_PORTS_OR_SKIP(ports, OpType::kConv2d);
  for (const KernelEntry* k : ports) {
    test::Rng rng(seed);
    int ran = 0;
    const int n = test::iterations(300);
    for (int i = 0; i < n; ++i) {
      SCOPED_TRACE(i);
      ConvShape s;
      s.n = rng.chance(0.2) ? 2 : 1;
      s.in_h = rng.uniform(1, 13);
      s.in_w = rng.uniform(1, 41);
      s.in_c = rng.chance(0.5) ? edge_channels(rng) : rng.uniform(1, 40);
      s.out_c = rng.uniform(1, cout_limit(*k) > 0 ? cout_limit(*k) : 4);
      s.k_h = rng.uniform(1, 5);
      s.k_w = rng.uniform(1, 5);
      s.s_h = rng.uniform(1, 4);
      s.s_w = rng.uniform(1, 4);
      if (rng.chance(0.7)) {
        test::tf_same_padding(s.in_h, s.k_h, s.s_h, &s.out_h, &s.pad_top, &s.pad_bottom);
        test::tf_same_padding(s.in_w, s.k_w, s.s_w, &s.out_w, &s.pad_left, &s.pad_right);
      } else {
        if (s.in_h < s.k_h || s.in_w < s.k_w) continue;
        s.out_h = (s.in_h - s.k_h) / s.s_h + 1;
        s.out_w = (s.in_w - s.k_w) / s.s_w + 1;
      }
      const int r = compare_conv(ref, *k, test::random_conv_s8_case(rng, s));
      EXPECT_EQ(r, 1) << k->name;
      ran += r;
      if (testing::Test::HasFailure()) return;
    }
    std::printf("[ %-8s ] %s: %d few-output-channel cases byte-identical\n", "CASES", k->name, ran);
  }
}

TEST(X86KernelsTest, TConv2dS8DeepTamShapes) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  const KernelEntry& ref = test::reference_entry(OpType::kTConv2d, KernelDomain::kS8);
  DEEPTAM_PORTS_OR_SKIP(ports, OpType::kTConv2d);
  for (const KernelEntry* k : ports) {
    test::Rng rng(seed);
    // std::array, not compound literals: a compound literal's lifetime ends with the
    // initializer list's full expression (clang's ASan: stack-use-after-scope).
    for (const std::array<int, 4>& g : {std::array<int, 4>{3, 4, 512, 256},
                                        {5, 7, 384, 128},
                                        {8, 10, 128, 64},
                                        {6, 5, 4, 4},
                                        {7, 9, 97, 32}}) {
      ConvShape s;
      s.transposed = true;
      s.in_h = g[0];
      s.in_w = g[1];
      s.in_c = g[2];
      s.out_c = g[3];
      s.k_h = s.k_w = 4;
      s.s_h = s.s_w = 2;
      s.pad_top = s.pad_left = 1;
      s.out_h = 2 * s.in_h;
      s.out_w = 2 * s.in_w;
      EXPECT_EQ(compare_conv(ref, *k, test::random_conv_s8_case(rng, s)), expected_support(*k, s))
          << k->name;
      if (testing::Test::HasFailure()) return;
    }
  }
}

// Shift classes per 16-channel block, which random cases mix only by chance: a port epilogue that
// specializes on them (e.g. a 32-bit path when every live pair has shift <= -2, total - 1 >= 32:
// hi32(p) >> (total - 33)) must stay exact. Forced: (0) every live pair with shift <= -2,
// including the ends -2 and -31; (1) the same with one pair of one channel moved to shift -1..30;
// (2) every shift exactly -2. (A 32-bit VNNI epilogue with an off-by-one shift fails these while
// the random-shape tests passed it.)
void requant_path_test(OpType op, bool transposed, int base_iterations) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  const KernelEntry& ref = test::reference_entry(op, KernelDomain::kS8);
  DEEPTAM_PORTS_OR_SKIP(ports, op);
  for (const KernelEntry* k : ports) {
    test::Rng rng(seed);
    int ran = 0;
    const int n = test::iterations(base_iterations);
    for (int i = 0; i < n; ++i) {
      SCOPED_TRACE(i);
      const ConvShape s = random_shape(rng, transposed, k);
      ConvS8Case c = test::random_conv_s8_case(rng, s);
      const int variant = i % 3;
      for (int o = 0; o < s.out_c; ++o) {
        for (int side = 0; side < 2; ++side) {
          int32_t& shift = c.requant[static_cast<size_t>(4 * o + 2 * side + 1)];
          if (variant == 2) {
            shift = -2;
          } else if (shift > -2) {
            shift = rng.pick(std::vector<int32_t>{-2, -31, rng.uniform(-31, -2)});
          }
        }
      }
      if (variant == 1) {
        const int o = rng.uniform(0, s.out_c - 1), side = rng.uniform(0, 1);
        int32_t& mult = c.requant[static_cast<size_t>(4 * o + 2 * side)];
        if (mult == 0) mult = 1 << 30;
        c.requant[static_cast<size_t>(4 * o + 2 * side + 1)] =
            rng.pick(std::vector<int32_t>{-1, 0, 30, rng.uniform(-1, 30)});
      }
      ran += compare_conv(ref, *k, c);
      if (testing::Test::HasFailure()) return;
    }
    std::printf("[ %-8s ] %s: %d of %d forced-shift cases byte-identical\n", "CASES", k->name, ran,
                n);
    EXPECT_GT(ran, n / 2) << k->name << " supports too few cases";
  }
}

TEST(X86KernelsTest, Conv2dS8RequantEpiloguePaths) {
  requant_path_test(OpType::kConv2d, false, 300);
}

TEST(X86KernelsTest, TConv2dS8RequantEpiloguePaths) {
  requant_path_test(OpType::kTConv2d, true, 200);
}

// ------------------------------------------------------------------------------------------------
// fc
// ------------------------------------------------------------------------------------------------
int compare_fc(const KernelEntry& ref, const KernelEntry& k, test::Rng& rng, int n, int h, int w,
               int c, int nout) {
  const FlattenOrder order = rng.chance(0.5) ? FlattenOrder::kNhwc : FlattenOrder::kChannelMajor;
  const int nin = h * w * c;
  const DType xt = rng.chance(0.2) ? DType::kU8 : DType::kS8;
  const bool u8 = xt == DType::kU8;
  const int32_t lo = u8 ? 0 : -128, hi = u8 ? 255 : 127;
  const int32_t xps = c + (rng.chance(0.3) ? rng.uniform(1, 3) : 0);
  const int32_t yps = nout + (rng.chance(0.3) ? rng.uniform(1, 3) : 0);
  HostTensor x(xt, n, h, w, c, xps), wt(DType::kS8, nout, 1, 1, nin), b(DType::kS32, 1, 1, 1, nout),
      rq(DType::kS32, 1, 1, nout, 4), y_ref(DType::kS8, n, 1, 1, nout, yps),
      y(DType::kS8, n, 1, 1, nout, yps);
  const int32_t zp = rng.pick(std::vector<int32_t>{lo, hi, rng.uniform(lo, hi)});
  x.set_quant(0.1f, zp);
  const int32_t zp_out = rng.pick(std::vector<int32_t>{-128, 127, rng.uniform(-128, 127)});
  y_ref.set_quant(0.1f, zp_out);
  y.set_quant(0.1f, zp_out);
  const int xmode = rng.uniform(0, 4);
  for (int64_t e = 0; e < x.view().elements(); ++e) {
    const int32_t v = xmode == 0 ? lo : (xmode == 1 ? hi : rng.uniform(lo, hi));
    if (u8) {
      x.flat<uint8_t>(e) = static_cast<uint8_t>(v);
    } else {
      x.flat<int8_t>(e) = static_cast<int8_t>(v);
    }
  }
  const int wmode = rng.uniform(0, 4);
  for (int64_t e = 0; e < wt.view().elements(); ++e) {
    wt.flat<int8_t>(e) =
        static_cast<int8_t>(wmode == 0 ? -127 : (wmode == 1 ? 127 : rng.uniform(-127, 127)));
  }
  const Activation act = static_cast<Activation>(rng.uniform(0, 2));
  const int64_t max_sum = int64_t{nin} * 127 * 255;
  const bool near = rng.chance(0.2) && max_sum < std::numeric_limits<int32_t>::max();
  std::vector<int32_t> bv(static_cast<size_t>(nout)), table(static_cast<size_t>(4 * nout));
  for (size_t o = 0; o < bv.size(); ++o) {
    const int64_t lim = std::numeric_limits<int32_t>::max() - max_sum;
    bv[o] =
        near ? static_cast<int32_t>(rng.chance(0.5) ? lim : -lim) : rng.uniform(-100000, 100000);
    int32_t mp = 0, sp = 0, mn = 0, sn = 0;
    const int mode = rng.uniform(0, 6);
    if (mode == 0) {
      mp = rng.pick(std::vector<int32_t>{1 << 30, std::numeric_limits<int32_t>::max()});
      sp = rng.pick(std::vector<int32_t>{-31, 30, rng.uniform(-31, 30)});
      mn = rng.pick(std::vector<int32_t>{1 << 30, std::numeric_limits<int32_t>::max()});
      sn = rng.pick(std::vector<int32_t>{-31, 30, sp});
    } else if (mode == 1) {
      mp = mn = 0;
    } else {
      const double real = 100.0 / (std::sqrt(static_cast<double>(nin)) * 127 * 90);
      EXPECT_TRUE(test::quantize_multiplier(real, &mp, &sp));
      EXPECT_TRUE(test::quantize_multiplier(real * 0.1, &mn, &sn));
    }
    table[4 * o] = mp;
    table[4 * o + 1] = sp;
    table[4 * o + 2] = mn;
    table[4 * o + 3] = sn;
  }
  b.assign<int32_t>(bv);
  rq.assign<int32_t>(table);
  test::CallBuilder cb_ref, cb;
  for (test::CallBuilder* p : {&cb_ref, &cb}) {
    p->in(x).in(wt).in(b).in(rq).out(p == &cb ? y : y_ref);
    p->attr(attr::kFlattenOrder, static_cast<int32_t>(order))
        .attr(attr::kFcActivation, static_cast<int32_t>(act))
        .attr_float(attr::kFcAlphaBits, 0.1f);
  }
  SCOPED_TRACE(testing::Message() << "fc " << n << "x" << h << "x" << w << "x" << c << " -> "
                                  << nout << " order " << static_cast<int>(order) << " zp " << zp
                                  << (u8 ? " u8" : " s8"));
  std::vector<TensorView> pi, po;
  if (!k.supports(cb.plan_call(&pi, &po, {1, 2, 3}))) return 0;
  run_entry(ref, cb_ref, true);
  run_entry(k, cb, true);
  EXPECT_TRUE(same_bytes(y_ref, y)) << k.name << " differs from " << ref.name;
  EXPECT_TRUE(y.canaries_intact());
  return 1;
}

TEST(X86KernelsTest, FcS8MatchesReference) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  const KernelEntry& ref = test::reference_entry(OpType::kFullyConnected, KernelDomain::kS8);
  DEEPTAM_PORTS_OR_SKIP(ports, OpType::kFullyConnected);
  for (const KernelEntry* k : ports) {
    test::Rng rng(seed);
    int ran = 0;
    const int n = test::iterations(600);
    for (int i = 0; i < n; ++i) {
      SCOPED_TRACE(i);
      const int c = rng.chance(0.5) ? edge_channels(rng) : rng.size(17);
      ran += compare_fc(ref, *k, rng, rng.chance(0.2) ? 2 : 1, rng.size(9), rng.size(9), c,
                        rng.chance(0.5) ? edge_channels(rng) : rng.size(31));
      if (HasFailure()) return;
    }
    // The DeepTAM motion_fc1 shape class: a long input vector.
    ran += compare_fc(ref, *k, rng, 1, 5, 7, 256, 64 * 6 / 4);
    std::printf("[ %-8s ] %s: %d of %d cases supported and byte-identical\n", "CASES", k->name, ran,
                n + 1);
  }
}

// ------------------------------------------------------------------------------------------------
// Engine level: a DeepTAM-shaped int8 graph (tracking encoder block at level-1 resolution:
// separable 3x1/1x3 convs with per-axis strides, a 3x3 head, k4 s2 transposed conv into a
// zero-copy concat, and a channel-major fc) run with the reference forced vs the default choice.
// ------------------------------------------------------------------------------------------------
class GraphBuilder {
 public:
  explicit GraphBuilder(uint32_t seed) : rng_(seed) {}
  quant::DtqWriter w;

  struct T {
    int32_t id, h, wd, c;
  };
  T input(int h, int wd, int c) {
    const int32_t id =
        w.add_activation("x", DType::kS8, {1, h, wd, c}, quant::QuantSpec::per_tensor(0.02f, -7));
    return {id, h, wd, c};
  }
  T conv(const std::string& name, const T& x, int kh, int kw, int sh, int sw, int cout, bool leaky,
         int zp) {
    int oh = 0, ow = 0, pt = 0, pb = 0, pl = 0, pr = 0;
    test::tf_same_padding(x.h, kh, sh, &oh, &pt, &pb);
    test::tf_same_padding(x.wd, kw, sw, &ow, &pl, &pr);
    const std::vector<int32_t> p = params(name, {cout, kh, kw, x.c}, cout, kh * kw * x.c);
    const int32_t y = w.add_activation(name, DType::kS8, {1, oh, ow, cout},
                                       quant::QuantSpec::per_tensor(0.05f, zp));
    w.add_op(OpType::kConv2d, name, {x.id, p[0], p[1], p[2]}, {y},
             {sh, sw, pt, pb, pl, pr, leaky ? 1 : 0, 0});
    return {y, oh, ow, cout};
  }
  T tconv(const std::string& name, const T& x, int cout, int zp) {
    const std::vector<int32_t> p = params(name, {cout, 4, 4, x.c}, cout, 4 * x.c);
    const int32_t y = w.add_activation(name, DType::kS8, {1, 2 * x.h, 2 * x.wd, cout},
                                       quant::QuantSpec::per_tensor(0.05f, zp));
    w.add_op(OpType::kTConv2d, name, {x.id, p[0], p[1], p[2]}, {y}, {2, 2, 1, 0, 1, 0, 1, 0});
    return {y, 2 * x.h, 2 * x.wd, cout};
  }
  T concat(const std::string& name, const T& a, const T& b, int zp) {
    const int32_t y = w.add_activation(name, DType::kS8, {1, a.h, a.wd, a.c + b.c},
                                       quant::QuantSpec::per_tensor(0.05f, zp));
    w.add_op(OpType::kConcat, name, {a.id, b.id}, {y}, {3});
    return {y, a.h, a.wd, a.c + b.c};
  }
  T fc(const std::string& name, const T& x, int nout) {
    const int nin = x.h * x.wd * x.c;
    const std::vector<int32_t> p = params(name, {nout, 1, 1, nin}, nout, nin);
    const int32_t y =
        w.add_activation(name, DType::kS8, {1, 1, 1, nout}, quant::QuantSpec::per_tensor(0.1f, 0));
    w.add_op(OpType::kFullyConnected, name, {x.id, p[0], p[1], p[2]}, {y},
             {static_cast<int32_t>(FlattenOrder::kChannelMajor), 0, 0});
    return {y, 1, 1, nout};
  }

 private:
  std::vector<int32_t> params(const std::string& name, std::vector<int32_t> dims, int cout,
                              int fan_in) {
    int64_t n = 1;
    for (int32_t d : dims) n *= d;
    std::vector<int8_t> wv(static_cast<size_t>(n));
    for (auto& v : wv) v = static_cast<int8_t>(rng_.uniform(-127, 127));
    quant::QuantSpec wq;
    for (int o = 0; o < cout; ++o) {
      wq.scale.push_back(0.01f);
      wq.zero_point.push_back(0);
    }
    std::vector<int32_t> bv(static_cast<size_t>(cout)), rq;
    for (auto& v : bv) v = rng_.uniform(-20000, 20000);
    // Output spread of about +-60 steps: M = 60 / (sqrt(fan_in) * 127 * 70).
    const double real = 60.0 / (std::sqrt(static_cast<double>(fan_in)) * 127.0 * 70.0);
    for (int o = 0; o < cout; ++o) {
      int32_t mp = 0, sp = 0, mn = 0, sn = 0;
      EXPECT_TRUE(test::quantize_multiplier(real * rng_.real(0.7, 1.4), &mp, &sp));
      EXPECT_TRUE(test::quantize_multiplier(real * 0.1, &mn, &sn));
      rq.insert(rq.end(), {mp, sp, mn, sn});
    }
    return {w.add_constant_s8(name + "/kernel", dims, wv, wq),
            w.add_constant_s32(name + "/bias", {cout}, bv),
            w.add_constant_s32(name + "/requant", {cout, 4}, rq)};
  }
  test::Rng rng_;
};

std::vector<uint8_t> deeptam_like_model() {
  GraphBuilder b(7);
  const GraphBuilder::T x = b.input(60, 80, 14);
  GraphBuilder::T c0 = b.conv("conv0y", x, 3, 1, 1, 1, 24, true, -20);
  c0 = b.conv("conv0x", c0, 1, 3, 1, 1, 24, true, -30);
  GraphBuilder::T c1 = b.conv("conv1y", c0, 3, 1, 2, 1, 24, true, -25);
  c1 = b.conv("conv1x", c1, 1, 3, 1, 2, 32, true, -10);  // concat zp
  GraphBuilder::T c2 = b.conv("conv2y", c1, 3, 1, 2, 1, 48, true, 5);
  c2 = b.conv("conv2x", c2, 1, 3, 1, 2, 64, true, -60);
  const GraphBuilder::T r1 = b.tconv("refine1/upconv", c2, 48, -10);
  const GraphBuilder::T cat = b.concat("refine1/concat", r1, c1, -10);  // zero-copy slices
  const GraphBuilder::T h = b.conv("head/conv1", cat, 3, 3, 1, 1, 24, true, 0);
  GraphBuilder::T m = b.conv("motion_conv1y", h, 5, 1, 4, 1, 32, true, -3);
  m = b.conv("motion_conv1x", m, 1, 5, 1, 4, 32, true, -3);
  const GraphBuilder::T out = b.fc("motion_fc1", m, 2 * 6 * 4);
  b.w.set_inputs({x.id});
  b.w.set_outputs({out.id, h.id});
  std::vector<uint8_t> bytes;
  EXPECT_EQ(b.w.serialize(&bytes), Status::kOk);
  return bytes;
}

// Runs the model once with `options` through `table`; returns the concatenated output bytes.
std::vector<uint8_t> run_model(const ModelView& model, const EngineOptions& options,
                               const std::vector<uint8_t>& input, std::vector<std::string>* names,
                               const KernelTable& table = default_kernels(),
                               size_t* packed_bytes = nullptr) {
  ArenaRequirements req;
  EXPECT_EQ(required_arena_bytes(model, table, host_isa(), options, &req), Status::kOk);
  if (packed_bytes != nullptr) *packed_bytes = req.packed_bytes;
  test::AlignedBlob arena(std::vector<uint8_t>(req.total_bytes, 0));
  Engine e;
  EXPECT_EQ(e.init(model, table, {arena.data(), req.total_bytes}, options), Status::kOk);
  EXPECT_EQ(input.size(), e.input_bytes(0));
  ConstByteSpan in{input.data(), input.size()};
  std::vector<std::vector<uint8_t>> outs(static_cast<size_t>(model.num_outputs()));
  std::vector<ByteSpan> out_spans;
  for (int32_t i = 0; i < model.num_outputs(); ++i) {
    outs[static_cast<size_t>(i)].assign(e.output_bytes(i), 0xCC);
    out_spans.push_back({outs[static_cast<size_t>(i)].data(), outs[static_cast<size_t>(i)].size()});
  }
  EXPECT_EQ(e.run(&in, 1, out_spans.data(), model.num_outputs()), Status::kOk)
      << e.last_error().message();
  for (int32_t i = 0; i < e.num_ops(); ++i) names->push_back(e.kernel_name(i));
  std::vector<uint8_t> all;
  for (const auto& o : outs) all.insert(all.end(), o.begin(), o.end());
  return all;
}

// A copy of the default table whose entries have no pack hook (every kernel packs into its
// workspace on each run). Entries live in static storage: the table points into it.
const KernelTable& table_without_packing() {
  static KernelEntry storage[static_cast<int>(OpType::kCount)][kNumDomains][16];
  static KernelTable table = [] {
    KernelTable t = default_kernels();
    for (int op = 0; op < static_cast<int>(OpType::kCount); ++op) {
      for (int d = 0; d < kNumDomains; ++d) {
        KernelList& l = t.lists[op][d];
        for (int32_t i = 0; i < l.count && i < 16; ++i) {
          storage[op][d][i] = l.entries[i];
          storage[op][d][i].pack_bytes = nullptr;
          storage[op][d][i].pack = nullptr;
        }
        l.entries = storage[op][d];
      }
    }
    return t;
  }();
  return table;
}

std::vector<uint8_t> test_input(test::Rng& rng, int mode) {
  std::vector<uint8_t> input(60 * 80 * 14);
  for (auto& v : input) {
    v = static_cast<uint8_t>(mode == 0 ? rng.uniform(0, 255) : (mode == 1 ? 0x80 : 0x7F));
  }
  return input;
}

// Each x86 path forced in turn (its kernels plus the reference fallback), with the table's pack
// hooks and without them: identical bytes to the reference, and packing really happened.
TEST(X86KernelsTest, EngineEachX86PathPackedAndUnpackedIdentical) {
  const std::vector<uint8_t> bytes = deeptam_like_model();
  test::AlignedBlob blob;
  ModelView model;
  ErrorInfo err;
  ASSERT_EQ(test::parse_bytes(bytes, &blob, &model, &err), Status::kOk) << err.message();
  test::Rng rng(test::test_seed());
  const std::vector<uint8_t> input = test_input(rng, 0);
  EngineOptions ref_opts;
  ref_opts.allowed = IsaSet::of(Isa::kReference);
  std::vector<std::string> ref_names;
  const std::vector<uint8_t> expected = run_model(model, ref_opts, input, &ref_names);
  for (const Isa isa : {Isa::kSse41, Isa::kAvx2, Isa::kAvx512Vnni}) {
    if (!default_kernels().runnable.contains(isa)) {
      std::printf("[ NOT RUN  ] engine with %s (not compiled or not on this host)\n",
                  isa_name(isa));
      continue;
    }
    SCOPED_TRACE(isa_name(isa));
    EngineOptions opts;
    opts.force_isa = true;
    opts.forced = isa;
    std::vector<std::string> names, names_np;
    size_t packed = 0, packed_np = 0;
    const std::vector<uint8_t> got =
        run_model(model, opts, input, &names, default_kernels(), &packed);
    const std::vector<uint8_t> got_np =
        run_model(model, opts, input, &names_np, table_without_packing(), &packed_np);
    ASSERT_EQ(expected.size(), got.size());
    ASSERT_EQ(expected.size(), got_np.size());
    EXPECT_TRUE(std::memcmp(expected.data(), got.data(), got.size()) == 0)
        << isa_name(isa) << " (packed at init) differs from the reference";
    EXPECT_TRUE(std::memcmp(got_np.data(), got.data(), got.size()) == 0)
        << isa_name(isa) << ": packed and unpacked runs differ";
    EXPECT_EQ(names, names_np);
    int ported = 0;
    for (const std::string& n : names) {
      ported += n.find(std::string("_") + isa_name(isa)) != std::string::npos ? 1 : 0;
    }
    EXPECT_GE(ported, 9) << "conv2d/tconv2d ops should run on " << isa_name(isa);
    EXPECT_GT(packed, 0u);
    EXPECT_EQ(packed_np, 0u);
    std::printf("  %s: %d ops on the path, %zu packed bytes, identical packed/unpacked/reference\n",
                isa_name(isa), ported, packed);
  }
}

TEST(X86KernelsTest, EngineReferenceVsDefaultIdentical) {
  const std::vector<uint8_t> bytes = deeptam_like_model();
  test::AlignedBlob blob;
  ModelView model;
  ErrorInfo err;
  ASSERT_EQ(test::parse_bytes(bytes, &blob, &model, &err), Status::kOk) << err.message();
  test::Rng rng(test::test_seed());
  for (int rep = 0; rep < 3; ++rep) {
    std::vector<uint8_t> input(60 * 80 * 14);
    const int mode = rep;  // random, all -128, all 127
    for (auto& v : input) {
      v = static_cast<uint8_t>(mode == 0 ? rng.uniform(0, 255) : (mode == 1 ? 0x80 : 0x7F));
    }
    EngineOptions ref_opts;
    ref_opts.allowed = IsaSet::of(Isa::kReference);
    std::vector<std::string> ref_names, names;
    const std::vector<uint8_t> expected = run_model(model, ref_opts, input, &ref_names);
    const std::vector<uint8_t> got = run_model(model, EngineOptions{}, input, &names);
    ASSERT_EQ(expected.size(), got.size());
    EXPECT_TRUE(std::memcmp(expected.data(), got.data(), got.size()) == 0)
        << "default kernel choice changed the graph output (input mode " << mode << ")";
    for (const std::string& n : ref_names) {
      EXPECT_TRUE(n.find("reference") != std::string::npos || n == "(elided)") << n;
    }
    if (rep == 0) {
      for (size_t i = 0; i < names.size(); ++i) std::printf("  op %zu: %s\n", i, names[i].c_str());
      // Some output values must be away from the clamps for the test to mean anything.
      int interior = 0;
      for (uint8_t v : got) interior += (v != 0x80 && v != 0x7F) ? 1 : 0;
      EXPECT_GT(interior, static_cast<int>(got.size() / 2));
    }
  }
}

}  // namespace
}  // namespace deeptam
