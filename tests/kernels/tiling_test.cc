// Kernels that tile (KernelEntry::tiles): every split of the output into contiguous tile ranges,
// each computed with its own workspace (filled with garbage), gives the bytes of the whole call,
// for every kernel of the default table this CPU runs. Engine::run() with threads > 1 relies on
// it (tests/core/engine_threads_test.cc checks whole models).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/ops.h"
#include "support/conv_case.h"
#include "support/kernel_test_util.h"
#include "support/quant_helpers.h"

namespace deeptam {
namespace {

using test::HostTensor;

struct Buffer {
  std::vector<uint8_t> bytes;
  void* aligned(size_t n) {
    bytes.assign(n + 64, 0x5A);  // garbage: kernels must not read workspace they did not write
    const auto p = reinterpret_cast<uintptr_t>(bytes.data());
    return bytes.data() + ((64 - (p & 63)) & 63);
  }
};

// The splits the engine uses for 2, 3 and 4 threads (and 7, more than most tile counts), and
// one unit per call.
std::vector<std::vector<int32_t>> splits(int32_t tiles) {
  std::vector<std::vector<int32_t>> out;
  for (int32_t t : {2, 3, 4, 7}) {
    const int32_t workers = t < tiles ? t : tiles;
    std::vector<int32_t> bounds;
    for (int32_t w = 0; w <= workers; ++w) {
      bounds.push_back(static_cast<int32_t>(int64_t{tiles} * w / workers));
    }
    out.push_back(bounds);
  }
  std::vector<int32_t> each;
  for (int32_t u = 0; u <= tiles; ++u) each.push_back(u);
  out.push_back(each);
  return out;
}

// Bytes of unit u of the output: a row of every pixel (by_rows), or kChannelTile channels of
// every pixel; [begin, end) byte ranges.
std::vector<std::pair<size_t, size_t>> unit_bytes(const TensorView& y, bool by_rows, int32_t u) {
  std::vector<std::pair<size_t, size_t>> r;
  const size_t es = dtype_size(y.dtype), ps = static_cast<size_t>(y.pixel_stride) * es;
  if (by_rows) {
    const size_t first = static_cast<size_t>(u) * static_cast<size_t>(y.w);
    r.emplace_back(first * ps, (first + static_cast<size_t>(y.w)) * ps);
    return r;
  }
  const int32_t c0 = u * 16, c1 = std::min(y.c, c0 + 16);
  for (int64_t p = 0; p < int64_t{y.n} * y.h * y.w; ++p) {
    r.emplace_back(static_cast<size_t>(p) * ps + static_cast<size_t>(c0) * es,
                   static_cast<size_t>(p) * ps + static_cast<size_t>(c1) * es);
  }
  return r;
}

// Runs `k` on `call` over the whole output, then tile by tile for every split, and compares
// every byte of the output buffer (canaries included); then each unit alone must write its own
// bytes and nothing else (a kernel that ignored the tile would pass the first check).
void check_tiles(const KernelEntry& k, const test::CallBuilder& cb, HostTensor* y, bool by_rows,
                 const std::string& what, int* checked) {
  SCOPED_TRACE(what);
  std::vector<TensorView> pi, po;
  const KernelCall plan = cb.plan_call(&pi, &po, {1, 2, 3});
  ASSERT_TRUE(k.supports(plan)) << k.name;
  const int32_t tiles = k.tiles(plan);
  ASSERT_GE(tiles, 1);
  const size_t ws_bytes = k.workspace(plan);
  Buffer packed_buf;
  const void* packed = nullptr;
  if (k.pack_bytes != nullptr && k.pack != nullptr) {
    void* p = packed_buf.aligned(k.pack_bytes(plan));
    ASSERT_EQ(k.pack(plan, p), Status::kOk);
    packed = p;
  }
  const size_t y_bytes = y->view().span_bytes() + 64;
  auto* y_data = static_cast<uint8_t*>(y->view().data);
  const std::vector<uint8_t> canaries(y_data, y_data + y_bytes);

  Buffer ws;
  KernelCall whole = cb.call();
  whole.workspace = ws.aligned(ws_bytes);
  whole.workspace_bytes = ws_bytes;
  whole.packed = packed;
  ASSERT_EQ(k.run(whole), Status::kOk) << k.name;
  const std::vector<uint8_t> expected(y_data, y_data + y_bytes);

  for (const std::vector<int32_t>& bounds : splits(tiles)) {
    std::memcpy(y_data, canaries.data(), y_bytes);
    for (size_t w = 0; w + 1 < bounds.size(); ++w) {
      Buffer own;  // each worker its own workspace
      KernelCall part = cb.call();
      part.workspace = own.aligned(ws_bytes);
      part.workspace_bytes = ws_bytes;
      part.packed = packed;
      part.tile_begin = bounds[w];
      part.tile_end = bounds[w + 1];
      ASSERT_EQ(k.run(part), Status::kOk) << k.name;
    }
    ASSERT_EQ(std::memcmp(y_data, expected.data(), y_bytes), 0)
        << k.name << ": " << bounds.size() - 1 << " tiles of " << tiles
        << " differ from the whole call";
  }
  ASSERT_EQ(tiles, by_rows ? y->view().n * y->view().h : (y->view().c + 15) / 16);
  for (int32_t u = 0; u < tiles; ++u) {
    std::memcpy(y_data, canaries.data(), y_bytes);
    Buffer own;
    KernelCall part = cb.call();
    part.workspace = own.aligned(ws_bytes);
    part.workspace_bytes = ws_bytes;
    part.packed = packed;
    part.tile_begin = u;
    part.tile_end = u + 1;
    ASSERT_EQ(k.run(part), Status::kOk) << k.name;
    std::vector<uint8_t> want(canaries);
    for (const auto& range : unit_bytes(y->view(), by_rows, u)) {
      std::memcpy(want.data() + range.first, expected.data() + range.first,
                  range.second - range.first);
    }
    size_t first_diff = 0;
    while (first_diff < y_bytes && y_data[first_diff] == want[first_diff]) ++first_diff;
    ASSERT_EQ(first_diff, y_bytes)
        << k.name << ": unit " << u << " of " << tiles
        << " wrote outside its tile (or not all of it): byte " << first_diff << " of " << y_bytes;
  }
  ++*checked;
}

template <typename Fn>
void for_each_tiled_kernel(OpType op, KernelDomain d, Fn fn) {
  const KernelTable& table = default_kernels();
  const KernelList& list = table.list(op, d);
  int tested = 0;
  for (int32_t e = 0; e < list.count; ++e) {
    const KernelEntry& k = list.entries[e];
    if (k.tiles == nullptr) continue;
    if (!table.runnable.contains(k.isa)) {
      // Not gtest's SKIPPED marker: ctest would read it as a skip of the whole test.
      std::printf("[ NOT RUN  ] %s (host lacks %s)\n", k.name, isa_name(k.isa));
      continue;
    }
    SCOPED_TRACE(k.name);
    int checked = 0;
    fn(k, &checked);
    EXPECT_GE(checked, 10) << k.name << ": too few cases it supports";
    std::printf("[ %-8s ] %s: %d cases, every split byte-identical\n", "CASES", k.name, checked);
    ++tested;
  }
  EXPECT_GE(tested, 1) << op_type_name(op) << ": no tiled kernel at all";
}

void conv_s8_cases(OpType op) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  for_each_tiled_kernel(op, KernelDomain::kS8, [&](const KernelEntry& k, int* checked) {
    test::Rng rng(seed);
    // Kernels for few output channels (conv2d_s8_cout2_*) support a small share of random shapes:
    // draw until each kernel has its cases, whatever the seed.
    const int want = test::iterations(60);
    for (int drawn = 0; *checked < want && drawn < 100 * want; ++drawn) {
      const test::ConvShape s = op == OpType::kConv2d ? test::random_conv_shape(rng, 40)
                                                      : test::random_tconv_shape(rng, 40);
      const test::ConvS8Case c = test::random_conv_s8_case(rng, s);
      test::ConvS8Tensors t(c);
      std::vector<TensorView> pi, po;
      if (!k.supports(t.cb.plan_call(&pi, &po, {1, 2, 3}))) continue;
      check_tiles(k, t.cb, &t.y, true, c.describe(), checked);
      if (testing::Test::HasFatalFailure()) return;
    }
  });
}

TEST(TilingTest, Conv2dS8) { conv_s8_cases(OpType::kConv2d); }
TEST(TilingTest, TConv2dS8) { conv_s8_cases(OpType::kTConv2d); }

void conv_f32_cases(OpType op) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  for_each_tiled_kernel(op, KernelDomain::kF32, [&](const KernelEntry& k, int* checked) {
    test::Rng rng(seed);
    for (int i = 0; i < test::iterations(40); ++i) {
      const test::ConvShape s = op == OpType::kConv2d ? test::random_conv_shape(rng, 20)
                                                      : test::random_tconv_shape(rng, 20);
      HostTensor x(DType::kF32, s.n, s.in_h, s.in_w, s.in_c);
      HostTensor w(DType::kF32, s.out_c, s.k_h, s.k_w, s.in_c);
      HostTensor b(DType::kF32, 1, 1, 1, s.out_c);
      HostTensor y(DType::kF32, s.n, s.out_h, s.out_w, s.out_c,
                   s.out_c + (rng.chance(0.3) ? 2 : 0));
      for (HostTensor* t : {&x, &w, &b}) {
        for (int64_t e = 0; e < t->view().elements(); ++e) {
          t->flat<float>(e) = static_cast<float>(rng.real(-1.0, 1.0));
        }
      }
      test::CallBuilder cb;
      cb.in(x).in(w).in(b).out(y);
      cb.attr(attr::kStrideH, s.s_h).attr(attr::kStrideW, s.s_w);
      cb.attr(attr::kPadTop, s.pad_top).attr(attr::kPadBottom, s.pad_bottom);
      cb.attr(attr::kPadLeft, s.pad_left).attr(attr::kPadRight, s.pad_right);
      cb.attr(attr::kActivation, rng.uniform(0, 2)).attr_float(attr::kAlphaBits, 0.1f);
      check_tiles(k, cb, &y, true, s.describe(), checked);
      if (testing::Test::HasFatalFailure()) return;
    }
  });
}

TEST(TilingTest, Conv2dF32) { conv_f32_cases(OpType::kConv2d); }
TEST(TilingTest, TConv2dF32) { conv_f32_cases(OpType::kTConv2d); }

void fc_cases(KernelDomain d) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  const bool s8 = d == KernelDomain::kS8;
  for_each_tiled_kernel(OpType::kFullyConnected, d, [&](const KernelEntry& k, int* checked) {
    test::Rng rng(seed);
    for (int i = 0; i < test::iterations(60); ++i) {
      const int32_t n = rng.chance(0.2) ? 2 : 1, h = rng.size(7), w = rng.size(7), c = rng.size(33),
                    nout = rng.uniform(1, 75);
      const int32_t nin = h * w * c;
      const DType dt = s8 ? DType::kS8 : DType::kF32;
      HostTensor x(dt, n, h, w, c, c + (rng.chance(0.3) ? 3 : 0));
      HostTensor wt(dt, nout, 1, 1, nin);
      HostTensor b(s8 ? DType::kS32 : DType::kF32, 1, 1, 1, nout);
      HostTensor rq(DType::kS32, 1, 1, nout, 4);
      HostTensor y(dt, n, 1, 1, nout, nout + (rng.chance(0.3) ? 5 : 0));
      test::CallBuilder cb;
      if (s8) {
        x.set_quant(0.1f, rng.uniform(-128, 127));
        y.set_quant(0.1f, rng.uniform(-128, 127));
        for (int64_t e = 0; e < x.view().elements(); ++e) {
          x.flat<int8_t>(e) = static_cast<int8_t>(rng.uniform(-128, 127));
        }
        for (int64_t e = 0; e < wt.view().elements(); ++e) {
          wt.flat<int8_t>(e) = static_cast<int8_t>(rng.uniform(-127, 127));
        }
        std::vector<int32_t> table(static_cast<size_t>(4 * nout));
        for (int32_t o = 0; o < nout; ++o) {
          b.flat<int32_t>(o) = rng.uniform(-100000, 100000);
          const double real = 1.0 / (std::sqrt(double(nin)) * 127 * 90);
          ASSERT_TRUE(
              test::quantize_multiplier(real, &table[size_t(4 * o)], &table[size_t(4 * o + 1)]));
          ASSERT_TRUE(test::quantize_multiplier(real * 0.1, &table[size_t(4 * o + 2)],
                                                &table[size_t(4 * o + 3)]));
        }
        rq.assign(table);
        cb.in(x).in(wt).in(b).in(rq).out(y);
      } else {
        for (HostTensor* t : {&x, &wt, &b}) {
          for (int64_t e = 0; e < t->view().elements(); ++e) {
            t->flat<float>(e) = static_cast<float>(rng.real(-1.0, 1.0));
          }
        }
        cb.in(x).in(wt).in(b).out(y);
      }
      cb.attr(attr::kFlattenOrder, rng.uniform(0, 1)).attr(attr::kFcActivation, rng.uniform(0, 2));
      cb.attr_float(attr::kFcAlphaBits, 0.1f);
      check_tiles(k, cb, &y, false,
                  "fc " + std::to_string(n) + "x" + std::to_string(h) + "x" + std::to_string(w) +
                      "x" + std::to_string(c) + " -> " + std::to_string(nout),
                  checked);
      if (testing::Test::HasFatalFailure()) return;
    }
  });
}

TEST(TilingTest, FcS8) { fc_cases(KernelDomain::kS8); }
TEST(TilingTest, FcF32) { fc_cases(KernelDomain::kF32); }

// quantize (f32 -> s8) and dequantize (s8 -> f32): dense and padded pixels, per tensor and per
// channel.
void convert_cases(OpType op) {
  const uint64_t seed = test::test_seed();
  DEEPTAM_TRACE_SEED(seed);
  const bool to_s8 = op == OpType::kQuantize;
  for_each_tiled_kernel(op, KernelDomain::kS8, [&](const KernelEntry& k, int* checked) {
    test::Rng rng(seed);
    for (int i = 0; i < test::iterations(40); ++i) {
      const int32_t n = rng.chance(0.2) ? 2 : 1, h = rng.size(9), w = rng.size(20),
                    c = rng.size(20);
      const bool dense = rng.chance(0.5), per_channel = rng.chance(0.5);
      HostTensor x(to_s8 ? DType::kF32 : DType::kS8, n, h, w, c, dense ? c : c + 2);
      HostTensor y(to_s8 ? DType::kS8 : DType::kF32, n, h, w, c, dense ? c : c + 1);
      std::vector<float> sc(size_t(per_channel ? c : 1));
      std::vector<int32_t> zp(sc.size());
      for (size_t j = 0; j < sc.size(); ++j) {
        sc[j] = static_cast<float>(rng.real(0.01, 0.1));
        zp[j] = rng.uniform(-128, 127);
      }
      (to_s8 ? y : x).set_quant(sc, zp, 3);
      for (int64_t e = 0; e < x.view().elements(); ++e) {
        if (to_s8) {
          x.flat<float>(e) = static_cast<float>(rng.real(-10.0, 10.0));
        } else {
          x.flat<int8_t>(e) = static_cast<int8_t>(rng.uniform(-128, 127));
        }
      }
      test::CallBuilder cb;
      cb.in(x).out(y);
      check_tiles(k, cb, &y, true,
                  std::to_string(n) + "x" + std::to_string(h) + "x" + std::to_string(w) + "x" +
                      std::to_string(c),
                  checked);
      if (testing::Test::HasFatalFailure()) return;
    }
  });
}

TEST(TilingTest, QuantizeS8) { convert_cases(OpType::kQuantize); }
TEST(TilingTest, DequantizeS8) { convert_cases(OpType::kDequantize); }

}  // namespace
}  // namespace deeptam
