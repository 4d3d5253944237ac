// Engine and memory planner: exact arena sizes, refusal one byte short, canary high-water mark,
// zero heap allocations in run(), writes confined to the arena and the outputs, read-only
// weights, zero-copy concat equal to the copying path.
#include <sys/mman.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "deeptam/dispatch.h"
#include "deeptam/engine.h"
#include "deeptam/model.h"
#include "quant/dtq_writer.h"
#include "quant/multiplier.h"
#include "support/alloc_counter.h"

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define DEEPTAM_TEST_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define DEEPTAM_TEST_ASAN 1
#endif
#if DEEPTAM_TEST_ASAN
#include <sanitizer/asan_interface.h>
#endif

namespace deeptam {
namespace {

using quant::DtqWriter;
using quant::QuantSpec;

struct ConvSpec {
  int kh, kw, sh, sw, pt, pb, pl, pr;
  Activation act;
};

// Adds an s8 conv2d (or tconv2d) with random per-channel weights and exact requant tables.
void add_conv_s8(DtqWriter* w, std::mt19937* rng, const std::string& name, OpType type, int32_t x,
                 int cin, int cout, const ConvSpec& c, float s_in, int32_t y, float s_out) {
  std::uniform_int_distribution<int> wdist(-127, 127), bdist(-2000, 2000);
  std::uniform_real_distribution<float> sdist(0.002f, 0.02f);
  std::vector<int8_t> weights(static_cast<size_t>(cout * c.kh * c.kw * cin));
  for (int8_t& v : weights) v = static_cast<int8_t>(wdist(*rng));
  std::vector<int32_t> bias(static_cast<size_t>(cout));
  for (int32_t& v : bias) v = bdist(*rng);
  std::vector<float> ws(static_cast<size_t>(cout));
  std::vector<int32_t> rq;
  for (int o = 0; o < cout; ++o) {
    ws[static_cast<size_t>(o)] = sdist(*rng);
    RequantChannel ch{};
    const double alpha = c.act == Activation::kLeakyRelu ? 0.1 : 1.0;
    EXPECT_EQ(quant::requant_channel(double{s_in} * ws[static_cast<size_t>(o)] / s_out, alpha, &ch),
              Status::kOk);
    rq.insert(rq.end(), {ch.mult_pos, ch.shift_pos, ch.mult_neg, ch.shift_neg});
  }
  const int32_t wt = w->add_constant_s8(name + "/kernel", {cout, c.kh, c.kw, cin}, weights,
                                        QuantSpec{ws, std::vector<int32_t>(ws.size(), 0), 0});
  const int32_t bt = w->add_constant_s32(name + "/bias", {cout}, bias);
  const int32_t rt = w->add_constant_s32(name + "/requant", {cout, 4}, rq);
  w->add_op(type, name, {x, wt, bt, rt}, {y},
            {c.sh, c.sw, c.pt, c.pb, c.pl, c.pr, static_cast<int32_t>(c.act), 0});
}

// A small DeepTAM-like s8 graph: separable strided convs, a transposed conv, a zero-copy concat
// with a second branch, and a head. Two outputs; output 0 is also consumed inside the graph.
std::vector<uint8_t> make_test_model(uint32_t seed) {
  std::mt19937 rng(seed);
  DtqWriter w;
  const float sx = 0.02f, sa = 0.05f, sb = 0.04f, sc = 0.03f, sf = 0.1f;
  const int32_t x =
      w.add_activation("x", DType::kS8, {1, 12, 10, 3}, QuantSpec::per_tensor(sx, -5));
  const int32_t a = w.add_activation("a", DType::kS8, {1, 6, 10, 8}, QuantSpec::per_tensor(sa, 3));
  const int32_t b = w.add_activation("b", DType::kS8, {1, 6, 5, 8}, QuantSpec::per_tensor(sb, -2));
  const int32_t c = w.add_activation("c", DType::kS8, {1, 12, 10, 6}, QuantSpec::per_tensor(sc, 1));
  const int32_t d = w.add_activation("d", DType::kS8, {1, 12, 10, 5}, QuantSpec::per_tensor(sc, 1));
  const int32_t e =
      w.add_activation("e", DType::kS8, {1, 12, 10, 11}, QuantSpec::per_tensor(sc, 1));
  const int32_t f = w.add_activation("f", DType::kS8, {1, 12, 10, 4}, QuantSpec::per_tensor(sf, 0));
  add_conv_s8(&w, &rng, "conv1y", OpType::kConv2d, x, 3, 8,
              {3, 1, 2, 1, 0, 1, 0, 0, Activation::kLeakyRelu}, sx, a, sa);
  add_conv_s8(&w, &rng, "conv1x", OpType::kConv2d, a, 8, 8,
              {1, 3, 1, 2, 0, 0, 0, 1, Activation::kLeakyRelu}, sa, b, sb);
  add_conv_s8(&w, &rng, "refine/upconv", OpType::kTConv2d, b, 8, 6,
              {4, 4, 2, 2, 1, 0, 1, 0, Activation::kLeakyRelu}, sb, c, sc);
  add_conv_s8(&w, &rng, "skip", OpType::kConv2d, x, 3, 5,
              {3, 3, 1, 1, 1, 1, 1, 1, Activation::kLeakyRelu}, sx, d, sc);
  w.add_op(OpType::kConcat, "concat", {c, d}, {e}, {3});
  add_conv_s8(&w, &rng, "predict", OpType::kConv2d, e, 11, 4,
              {1, 1, 1, 1, 0, 0, 0, 0, Activation::kNone}, sc, f, sf);
  w.set_inputs({x});
  w.set_outputs({b, f});
  w.set_meta("role", "test");
  std::vector<uint8_t> bytes;
  std::string error;
  EXPECT_EQ(w.serialize(&bytes, &error), Status::kOk) << error;
  return bytes;
}

// 64-byte aligned copy of a blob (std::vector gives no such guarantee).
struct AlignedBlob {
  explicit AlignedBlob(const std::vector<uint8_t>& bytes) : size(bytes.size()) {
    data = static_cast<uint8_t*>(std::aligned_alloc(64, (size + 63) / 64 * 64));
    std::memcpy(data, bytes.data(), size);
  }
  ~AlignedBlob() { std::free(data); }
  uint8_t* data;
  size_t size;
};

class EngineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    blob_ = std::make_unique<AlignedBlob>(make_test_model(7));
    ErrorInfo err;
    ASSERT_EQ(ModelView::parse(blob_->data, blob_->size, &model_, &err), Status::kOk)
        << err.message();
    ASSERT_EQ(required_arena_bytes(model_, default_kernels(), default_kernels().runnable, {}, &req_,
                                   &err),
              Status::kOk)
        << err.message();
    input_.resize(12 * 10 * 3);
    std::mt19937 rng(3);
    for (int8_t& v : input_) v = static_cast<int8_t>(static_cast<int>(rng() % 256) - 128);
  }

  // Runs with an arena of `bytes` inside a buffer with `guard` canary bytes on both sides.
  Status run_once(size_t bytes, uint8_t canary, std::vector<uint8_t>* buffer, size_t guard,
                  std::vector<int8_t>* out0, std::vector<int8_t>* out1,
                  EngineOptions options = {}) {
    buffer->assign(guard + bytes + guard + 64, canary);
    uint8_t* base = buffer->data();
    uint8_t* arena = base + ((64 - reinterpret_cast<uintptr_t>(base + guard) % 64) % 64) + guard;
    arena_offset_ = static_cast<size_t>(arena - base);
    Engine engine;
    DEEPTAM_RETURN_IF_ERROR(engine.init(model_, default_kernels(), {arena, bytes}, options));
    out0->assign(engine.output_bytes(0), 0);
    out1->assign(engine.output_bytes(1), 0);
    const ConstByteSpan in{input_.data(), input_.size()};
    const ByteSpan outs[2] = {{out0->data(), out0->size()}, {out1->data(), out1->size()}};
    return engine.run(&in, 1, outs, 2);
  }

  std::unique_ptr<AlignedBlob> blob_;
  ModelView model_;
  ArenaRequirements req_;
  std::vector<int8_t> input_;
  size_t arena_offset_ = 0;
};

TEST_F(EngineTest, ExactArenaRunsAndOneByteLessIsRefusedUntouched) {
  std::vector<uint8_t> buf;
  std::vector<int8_t> o0, o1;
  EXPECT_EQ(run_once(req_.total_bytes, 0xA5, &buf, 256, &o0, &o1), Status::kOk);

  alignas(64) static uint8_t small[1 << 16];
  ASSERT_LT(req_.total_bytes, sizeof small);
  std::memset(small, 0x5A, sizeof small);
  Engine engine;
  EXPECT_EQ(engine.init(model_, default_kernels(), {small, req_.total_bytes - 1}),
            Status::kArenaTooSmall);
  EXPECT_NE(std::strstr(engine.last_error().message(), "1 more"), nullptr)
      << engine.last_error().message();
  for (size_t i = 0; i < sizeof small; ++i) ASSERT_EQ(small[i], 0x5A) << "byte " << i << " written";
}

TEST_F(EngineTest, MisalignedArenaIsRefused) {
  alignas(64) static uint8_t buf[1 << 16];
  Engine engine;
  EXPECT_EQ(engine.init(model_, default_kernels(), {buf + 8, sizeof buf - 8}), Status::kMisaligned);
}

TEST_F(EngineTest, HighWaterMarkEqualsReportedSizeAndNothingOutsideIsWritten) {
  size_t high = 0;
  const size_t guard = 4096;
  for (uint8_t canary : {uint8_t{0x00}, uint8_t{0xA5}, uint8_t{0xFF}}) {
    std::vector<uint8_t> buf;
    std::vector<int8_t> o0, o1;
    ASSERT_EQ(run_once(req_.total_bytes, canary, &buf, guard, &o0, &o1), Status::kOk);
    for (size_t i = 0; i < arena_offset_; ++i) ASSERT_EQ(buf[i], canary) << "before arena: " << i;
    for (size_t i = arena_offset_ + req_.total_bytes; i < buf.size(); ++i) {
      ASSERT_EQ(buf[i], canary) << "after arena: " << i - arena_offset_;
    }
    for (size_t i = req_.total_bytes; i-- > 0;) {
      if (buf[arena_offset_ + i] != canary) {
        high = std::max(high, i + 1);
        break;
      }
    }
  }
  EXPECT_EQ(high, req_.total_bytes);
}

TEST_F(EngineTest, RequirementsMatchInitAndPlannerIsTight) {
  std::vector<uint8_t> arena(req_.total_bytes + 64);
  uint8_t* p = arena.data() + (64 - reinterpret_cast<uintptr_t>(arena.data()) % 64) % 64;
  Engine engine;
  ASSERT_EQ(engine.init(model_, default_kernels(), {p, req_.total_bytes}), Status::kOk);
  EXPECT_EQ(engine.requirements().total_bytes, req_.total_bytes);
  EXPECT_EQ(req_.init_peak_bytes, req_.total_bytes);
  EXPECT_GE(req_.scratch_bytes, req_.live_lower_bound_bytes);
  EXPECT_LE(static_cast<double>(req_.scratch_bytes),
            1.15 * static_cast<double>(req_.live_lower_bound_bytes) + 64.0 * req_.num_buffers);
  EXPECT_EQ(req_.num_elided_ops, 1);
  EXPECT_STREQ(engine.kernel_name(4), "(elided)");
  for (int32_t i = 0; i < engine.num_ops(); ++i) {
    if (i != 4) EXPECT_NE(std::string(engine.kernel_name(i)).find("_s8"), std::string::npos);
  }
}

TEST_F(EngineTest, ZeroCopyConcatGivesTheSameBytesAsCopying) {
  std::vector<uint8_t> buf;
  std::vector<int8_t> a0, a1, b0, b1;
  ASSERT_EQ(run_once(req_.total_bytes, 0, &buf, 64, &a0, &a1), Status::kOk);
  EngineOptions copy;
  copy.zero_copy = false;
  ArenaRequirements req_copy;
  ASSERT_EQ(
      required_arena_bytes(model_, default_kernels(), default_kernels().runnable, copy, &req_copy),
      Status::kOk);
  // Without kernel workspaces in the picture (reference kernels), aliasing saves the concat's
  // input buffers.
  EngineOptions ref, ref_copy;
  ref.allowed = ref_copy.allowed = IsaSet::of(Isa::kReference);
  ref_copy.zero_copy = false;
  ArenaRequirements r_alias, r_copy;
  ASSERT_EQ(
      required_arena_bytes(model_, default_kernels(), default_kernels().runnable, ref, &r_alias),
      Status::kOk);
  ASSERT_EQ(required_arena_bytes(model_, default_kernels(), default_kernels().runnable, ref_copy,
                                 &r_copy),
            Status::kOk);
  EXPECT_GT(r_copy.scratch_bytes, r_alias.scratch_bytes);
  ASSERT_EQ(run_once(req_copy.total_bytes, 0, &buf, 64, &b0, &b1, copy), Status::kOk);
  EXPECT_EQ(a0, b0);
  EXPECT_EQ(a1, b1);
  // Not a constant output: the head saw real data.
  int distinct = 0;
  for (size_t i = 1; i < a1.size(); ++i) distinct += a1[i] != a1[0];
  EXPECT_GT(distinct, 0);
}

TEST_F(EngineTest, NoHeapAllocationDuringRun) {
  if (!test::alloc_counter_active())
    GTEST_SKIP() << "allocation hooks unavailable (sanitizer build)";
  std::vector<uint8_t> arena(req_.total_bytes + 64);
  uint8_t* p = arena.data() + (64 - reinterpret_cast<uintptr_t>(arena.data()) % 64) % 64;
  std::vector<int8_t> o0(12 * 10 * 4), o1(6 * 5 * 8);
  Engine engine;
  ASSERT_EQ(engine.init(model_, default_kernels(), {p, req_.total_bytes}), Status::kOk);
  ASSERT_EQ(engine.output_bytes(0), o1.size());
  const ConstByteSpan in{input_.data(), input_.size()};
  const ByteSpan outs[2] = {{o1.data(), o1.size()}, {o0.data(), o0.size()}};
  const int64_t before = test::allocation_count();
  const Status s1 = engine.run(&in, 1, outs, 2);
  const Status s2 = engine.run(&in, 1, outs, 2);
  const int64_t after = test::allocation_count();
  EXPECT_EQ(s1, Status::kOk);
  EXPECT_EQ(s2, Status::kOk);
  EXPECT_EQ(after - before, 0) << "heap allocations during run()";
  // The counter works: an allocation here is seen.
  const int64_t probe = test::allocation_count();
  std::vector<int>* v = new std::vector<int>(10);
  EXPECT_GT(test::allocation_count(), probe);
  delete v;
}

#if DEEPTAM_TEST_ASAN
TEST_F(EngineTest, WritesStayInsideArenaAndOutputsUnderAsanGuards) {
  const size_t guard = 4096;
  std::vector<uint8_t> buf(guard + req_.total_bytes + guard + 64);
  uint8_t* arena =
      buf.data() + guard + (64 - reinterpret_cast<uintptr_t>(buf.data() + guard) % 64) % 64;
  ASAN_POISON_MEMORY_REGION(buf.data(), static_cast<size_t>(arena - buf.data()));
  uint8_t* end = arena + req_.total_bytes;
  ASAN_POISON_MEMORY_REGION(end, static_cast<size_t>(buf.data() + buf.size() - end));
  Engine engine;
  ASSERT_EQ(engine.init(model_, default_kernels(), {arena, req_.total_bytes}), Status::kOk);
  std::vector<int8_t> o0(engine.output_bytes(0)), o1(engine.output_bytes(1));
  const ConstByteSpan in{input_.data(), input_.size()};
  const ByteSpan outs[2] = {{o0.data(), o0.size()}, {o1.data(), o1.size()}};
  EXPECT_EQ(engine.run(&in, 1, outs, 2), Status::kOk);  // an out-of-arena write aborts here
  ASAN_UNPOISON_MEMORY_REGION(buf.data(), buf.size());
}
#endif

TEST_F(EngineTest, WeightsAndInputsMappedReadOnlyStillRun) {
  // Model and input in PROT_READ pages: a kernel writing to either would fault.
  const size_t page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
  const size_t model_pages = (blob_->size + page - 1) / page * page;
  void* m = mmap(nullptr, model_pages, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(m, MAP_FAILED);
  std::memcpy(m, blob_->data, blob_->size);
  void* in_page = mmap(nullptr, page, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(in_page, MAP_FAILED);
  std::memcpy(in_page, input_.data(), input_.size());
  ASSERT_EQ(mprotect(m, model_pages, PROT_READ), 0);
  ASSERT_EQ(mprotect(in_page, page, PROT_READ), 0);
  ModelView ro;
  ASSERT_EQ(ModelView::parse(m, blob_->size, &ro), Status::kOk);
  std::vector<uint8_t> arena(req_.total_bytes + 64);
  uint8_t* p = arena.data() + (64 - reinterpret_cast<uintptr_t>(arena.data()) % 64) % 64;
  Engine engine;
  ASSERT_EQ(engine.init(ro, default_kernels(), {p, req_.total_bytes}), Status::kOk);
  std::vector<int8_t> o0(engine.output_bytes(0)), o1(engine.output_bytes(1));
  const ConstByteSpan in{in_page, input_.size()};
  const ByteSpan outs[2] = {{o0.data(), o0.size()}, {o1.data(), o1.size()}};
  EXPECT_EQ(engine.run(&in, 1, outs, 2), Status::kOk);
  // The mapping really is read-only: a write faults.
  const TensorInfo weights = ro.tensor(ro.op(0).inputs[1]);
  volatile uint8_t* wp = static_cast<volatile uint8_t*>(const_cast<void*>(weights.data));
  EXPECT_DEATH({ *wp = 1; }, "");
  munmap(m, model_pages);
  munmap(in_page, page);
}

TEST_F(EngineTest, BadRunArgumentsAreRejected) {
  std::vector<uint8_t> arena(req_.total_bytes + 64);
  uint8_t* p = arena.data() + (64 - reinterpret_cast<uintptr_t>(arena.data()) % 64) % 64;
  Engine engine;
  const ConstByteSpan in{input_.data(), input_.size()};
  std::vector<int8_t> o0(6 * 5 * 8), o1(12 * 10 * 4);
  const ByteSpan outs[2] = {{o0.data(), o0.size()}, {o1.data(), o1.size()}};
  EXPECT_EQ(engine.run(&in, 1, outs, 2), Status::kInvalidArgument);  // before init
  ASSERT_EQ(engine.init(model_, default_kernels(), {p, req_.total_bytes}), Status::kOk);
  const ConstByteSpan short_in{input_.data(), input_.size() - 1};
  EXPECT_EQ(engine.run(&short_in, 1, outs, 2), Status::kInvalidArgument);
  EXPECT_NE(std::strstr(engine.last_error().message(), "input 0"), nullptr);
  EXPECT_EQ(engine.run(&in, 1, outs, 1), Status::kInvalidArgument);
  EXPECT_EQ(engine.run(&in, 1, outs, 2), Status::kOk);
}

TEST_F(EngineTest, ForcingAnIsaTheBuildOrCpuLacksIsUnsupported) {
  EngineOptions options;
  options.force_isa = true;
#if defined(__x86_64__)
  options.forced = Isa::kNeonDot;
#else
  options.forced = Isa::kAvx512Vnni;
#endif
  ArenaRequirements req;
  ErrorInfo err;
  EXPECT_EQ(required_arena_bytes(model_, default_kernels(), default_kernels().runnable, options,
                                 &req, &err),
            Status::kUnsupported);
  EXPECT_NE(std::strstr(err.message(), "forced ISA"), nullptr) << err.message();
  options.forced = Isa::kReference;
  EXPECT_EQ(required_arena_bytes(model_, default_kernels(), default_kernels().runnable, options,
                                 &req, &err),
            Status::kOk);
}

}  // namespace
}  // namespace deeptam

namespace deeptam {
namespace {

// A conv2d kernel with an init-time pack step: pack() copies the weights into the arena and
// run() uses only that copy (delegating to the reference with the packed weights).
size_t g_pack_calls = 0;
size_t packing_conv_pack_bytes(const KernelCall& call) { return call.inputs[1].span_bytes(); }
Status packing_conv_pack(const KernelCall& call, void* packed) {
  ++g_pack_calls;
  std::memcpy(packed, call.inputs[1].data, call.inputs[1].span_bytes());
  return Status::kOk;
}
const KernelEntry* reference_conv_s8() {
  const KernelList& l = default_kernels().list(OpType::kConv2d, KernelDomain::kS8);
  return &l.entries[l.count - 1];
}
bool packing_conv_supports(const KernelCall& call) { return reference_conv_s8()->supports(call); }
size_t packing_conv_workspace(const KernelCall&) { return 0; }
Status packing_conv_run(const KernelCall& call) {
  if (call.packed == nullptr) return Status::kInternal;
  TensorView in[kMaxOpInputs];
  for (int32_t k = 0; k < call.num_inputs; ++k) in[k] = call.inputs[k];
  in[1].data = const_cast<void*>(call.packed);  // the weights as packed at init
  KernelCall c = call;
  c.inputs = in;
  return reference_conv_s8()->run(c);
}

TEST_F(EngineTest, PackedWeightsLiveInThePersistentRegionAndArePackedOnce) {
  static KernelEntry entries[2];
  entries[0] = KernelEntry{"conv2d_s8_packtest_reference",
                           Isa::kReference,
                           packing_conv_supports,
                           packing_conv_workspace,
                           packing_conv_run,
                           packing_conv_pack_bytes,
                           packing_conv_pack};
  entries[1] = *reference_conv_s8();
  KernelTable table = default_kernels();
  table.lists[static_cast<int>(OpType::kConv2d)][static_cast<int>(KernelDomain::kS8)] = {entries,
                                                                                         2};
  ArenaRequirements req;
  ASSERT_EQ(required_arena_bytes(model_, table, table.runnable, {}, &req), Status::kOk);
  EXPECT_GT(req.packed_bytes, 0u);
  // Bookkeeping is the same; the packed weights come on top (the default table's port kernels
  // may pack too, so compare without each plan's packed bytes).
  EXPECT_EQ(req.persistent_bytes - req.packed_bytes, req_.persistent_bytes - req_.packed_bytes);
  EXPECT_EQ(req.total_bytes, req.persistent_bytes + req.scratch_bytes);

  std::vector<uint8_t> arena(req.total_bytes + 64);
  uint8_t* p = arena.data() + (64 - reinterpret_cast<uintptr_t>(arena.data()) % 64) % 64;
  Engine engine;
  g_pack_calls = 0;
  ASSERT_EQ(engine.init(model_, table, {p, req.total_bytes}), Status::kOk);
  EXPECT_EQ(g_pack_calls, 4u);  // one per conv2d op
  EXPECT_STREQ(engine.kernel_name(0), "conv2d_s8_packtest_reference");
  std::vector<int8_t> o0(engine.output_bytes(0)), o1(engine.output_bytes(1));
  const ConstByteSpan in{input_.data(), input_.size()};
  const ByteSpan outs[2] = {{o0.data(), o0.size()}, {o1.data(), o1.size()}};
  ASSERT_EQ(engine.run(&in, 1, outs, 2), Status::kOk);
  ASSERT_EQ(engine.run(&in, 1, outs, 2), Status::kOk);
  EXPECT_EQ(g_pack_calls, 4u) << "pack runs at init only";
  // Same bytes as the plain reference.
  std::vector<uint8_t> buf;
  std::vector<int8_t> r0, r1;
  ASSERT_EQ(run_once(req_.total_bytes, 0, &buf, 64, &r0, &r1), Status::kOk);
  EXPECT_EQ(o0, r0);
  EXPECT_EQ(o1, r1);
}

}  // namespace
}  // namespace deeptam

// Threads: the same bytes for 1..4 threads (every ISA path and the reference), arenas exact per
// thread count, no heap in a threaded run(), a failing worker stops every worker cleanly.
namespace deeptam {
namespace {

struct ThreadedRun {
  std::vector<int8_t> out0, out1;
  ArenaRequirements req;
};

class EngineThreadsTest : public EngineTest {
 protected:
  // required_arena_bytes for `threads`; runs at exactly that many bytes; one byte less refused.
  void run_threads(int32_t threads, bool reference, ThreadedRun* r) {
    WorkerPool pool;
    ASSERT_EQ(pool.start(threads), Status::kOk);
    EngineOptions options;
    options.threads = threads;
    options.pool = &pool;
    if (reference) options.allowed = IsaSet::of(Isa::kReference);
    ErrorInfo err;
    ASSERT_EQ(required_arena_bytes(model_, default_kernels(), default_kernels().runnable, options,
                                   &r->req, &err),
              Status::kOk)
        << err.message();
    std::vector<uint8_t> buf;
    ASSERT_EQ(run_once(r->req.total_bytes, 0xA5, &buf, 64, &r->out0, &r->out1, options),
              Status::kOk);
    std::vector<int8_t> s0, s1;
    EXPECT_EQ(run_once(r->req.total_bytes - 1, 0xA5, &buf, 64, &s0, &s1, options),
              Status::kArenaTooSmall);
  }
  // *engine on `pool` with all its threads, in *arena of exactly the required size (64-aligned).
  void init_on_pool(WorkerPool* pool, std::vector<uint8_t>* arena, Engine* engine) {
    EngineOptions options;
    options.threads = pool->num_threads();
    options.pool = pool;
    ArenaRequirements req;
    ASSERT_EQ(
        required_arena_bytes(model_, default_kernels(), default_kernels().runnable, options, &req),
        Status::kOk);
    arena->assign(req.total_bytes + 64, 0);
    uint8_t* p = arena->data() + (64 - reinterpret_cast<uintptr_t>(arena->data()) % 64) % 64;
    ASSERT_EQ(engine->init(model_, default_kernels(), {p, req.total_bytes}, options), Status::kOk);
  }
};

TEST_F(EngineThreadsTest, AnyThreadCountGivesTheSameBytesInAnExactArena) {
  for (const bool reference : {false, true}) {
    ThreadedRun one;
    run_threads(1, reference, &one);
    if (!reference) EXPECT_EQ(one.req.total_bytes, req_.total_bytes);  // threads = 1: as before
    for (int32_t t = 2; t <= 4; ++t) {
      SCOPED_TRACE(testing::Message() << t << " threads" << (reference ? ", reference" : ""));
      ThreadedRun r;
      run_threads(t, reference, &r);
      EXPECT_EQ(r.out0, one.out0);
      EXPECT_EQ(r.out1, one.out1);
      EXPECT_GE(r.req.total_bytes, one.req.total_bytes);
    }
  }
}

TEST_F(EngineThreadsTest, LayersAreSplitAndWorkspacesArePerWorker) {
  WorkerPool pool;
  ASSERT_EQ(pool.start(3), Status::kOk);
  std::vector<uint8_t> arena;
  Engine engine;
  init_on_pool(&pool, &arena, &engine);
  EXPECT_EQ(engine.threads(), 3);
  int split = 0;
  for (int32_t i = 0; i < engine.num_ops(); ++i) split += engine.op_workers(i) == 3 ? 1 : 0;
  EXPECT_GE(split, 4) << "every conv of the test model has >= 3 output rows";
}

TEST_F(EngineThreadsTest, ThreadCountAndPoolMustMatch) {
  EngineOptions options;
  ArenaRequirements req;
  for (const int32_t bad : {0, -1, kMaxThreads + 1}) {
    options.threads = bad;
    EXPECT_EQ(
        required_arena_bytes(model_, default_kernels(), default_kernels().runnable, options, &req),
        Status::kInvalidArgument);
  }
  options.threads = 2;
  ASSERT_EQ(
      required_arena_bytes(model_, default_kernels(), default_kernels().runnable, options, &req),
      Status::kOk);
  std::vector<uint8_t> arena(req.total_bytes + 64);
  uint8_t* p = arena.data() + (64 - reinterpret_cast<uintptr_t>(arena.data()) % 64) % 64;
  Engine engine;
  EXPECT_EQ(engine.init(model_, default_kernels(), {p, req.total_bytes}, options),
            Status::kInvalidArgument);  // no pool
  WorkerPool three;
  ASSERT_EQ(three.start(3), Status::kOk);
  options.pool = &three;
  EXPECT_EQ(engine.init(model_, default_kernels(), {p, req.total_bytes}, options),
            Status::kInvalidArgument);
  EXPECT_NE(std::strstr(engine.last_error().message(), "thread count"), nullptr)
      << engine.last_error().message();
  WorkerPool bad;
  EXPECT_EQ(bad.start(0), Status::kInvalidArgument);
  EXPECT_EQ(bad.start(kMaxThreads + 1), Status::kInvalidArgument);
  WorkerPool twice;
  ASSERT_EQ(twice.start(2), Status::kOk);
  EXPECT_EQ(twice.start(2), Status::kInvalidArgument);
}

TEST_F(EngineThreadsTest, NoHeapAllocationDuringThreadedRun) {
  if (!test::alloc_counter_active())
    GTEST_SKIP() << "allocation hooks unavailable (sanitizer build)";
  WorkerPool pool;
  ASSERT_EQ(pool.start(4), Status::kOk);
  std::vector<uint8_t> arena;
  Engine engine;
  init_on_pool(&pool, &arena, &engine);
  std::vector<int8_t> o0(engine.output_bytes(0)), o1(engine.output_bytes(1));
  const ConstByteSpan in{input_.data(), input_.size()};
  const ByteSpan outs[2] = {{o0.data(), o0.size()}, {o1.data(), o1.size()}};
  const int64_t before = test::allocation_count();
  Status s = Status::kOk;
  for (int i = 0; i < 20 && s == Status::kOk; ++i) s = engine.run(&in, 1, outs, 2);
  const int64_t after = test::allocation_count();
  EXPECT_EQ(s, Status::kOk);
  EXPECT_EQ(after - before, 0) << "heap allocations during a threaded run()";
}

// A tiled conv kernel whose tiles after the first fail: the worker that fails is not worker 0.
Status failing_tiles_run(const KernelCall& call) {
  if (call.tile_begin > 0) return Status::kInternal;
  return reference_conv_s8()->run(call);
}

TEST_F(EngineThreadsTest, AFailingWorkerStopsTheRunWithTheOpNamed) {
  static KernelEntry entry;
  entry = *reference_conv_s8();
  entry.name = "conv2d_s8_failtest_reference";
  entry.run = failing_tiles_run;
  KernelTable table = default_kernels();
  table.lists[static_cast<int>(OpType::kConv2d)][static_cast<int>(KernelDomain::kS8)] = {&entry, 1};
  WorkerPool pool;
  ASSERT_EQ(pool.start(2), Status::kOk);
  EngineOptions options;
  options.threads = 2;
  options.pool = &pool;
  ArenaRequirements req;
  ASSERT_EQ(required_arena_bytes(model_, table, table.runnable, options, &req), Status::kOk);
  std::vector<uint8_t> arena(req.total_bytes + 64);
  uint8_t* p = arena.data() + (64 - reinterpret_cast<uintptr_t>(arena.data()) % 64) % 64;
  Engine engine;
  ASSERT_EQ(engine.init(model_, table, {p, req.total_bytes}, options), Status::kOk);
  std::vector<int8_t> o0(engine.output_bytes(0)), o1(engine.output_bytes(1));
  const ConstByteSpan in{input_.data(), input_.size()};
  const ByteSpan outs[2] = {{o0.data(), o0.size()}, {o1.data(), o1.size()}};
  for (int i = 0; i < 3; ++i) {  // the pool stays usable after a failed run
    EXPECT_EQ(engine.run(&in, 1, outs, 2), Status::kInternal);
    EXPECT_EQ(engine.last_error_op(), 0);
    EXPECT_NE(std::strstr(engine.last_error().message(), "conv2d_s8_failtest_reference"), nullptr)
        << engine.last_error().message();
  }
}

// ---- BackgroundThread (the system's mapping runner) --------------------------------------------

struct CountTask {
  std::atomic<int32_t> calls{0};
  int64_t sum = 0;  // written by the task, read after wait(): visibility through the runner
  int64_t add = 0;
  static void run(void* p) {
    CountTask* t = static_cast<CountTask*>(p);
    // Long enough that wait() often finds the task still running.
    volatile int64_t spin = 0;
    for (int i = 0; i < 20000; ++i) spin = spin + i;
    t->sum += t->add;
    t->calls.fetch_add(1);
  }
};

TEST(BackgroundThreadTest, RunsEachTaskOnceOnItsThreadAndWaitSeesItsWrites) {
  BackgroundThread runner;
  EXPECT_TRUE(runner.finished());  // none started
  runner.wait();                   // returns at once
  ASSERT_EQ(runner.start_thread(), Status::kOk);
  EXPECT_EQ(runner.start_thread(), Status::kInvalidArgument);
  CountTask t;
  int64_t expect = 0;
  for (int i = 0; i < 2000; ++i) {
    t.add = i;
    expect += i;
    runner.start(&CountTask::run, &t);
    if (i % 3 == 0) {
      while (!runner.finished()) {
      }
    } else {
      runner.wait();
    }
    EXPECT_TRUE(runner.finished());
    ASSERT_EQ(t.sum, expect) << "task " << i;
  }
  EXPECT_EQ(t.calls.load(), 2000);
}

TEST(BackgroundThreadTest, WithoutItsThreadTheTaskRunsOnTheCaller) {
  BackgroundThread runner;
  CountTask t;
  t.add = 5;
  runner.start(&CountTask::run, &t);
  EXPECT_EQ(t.calls.load(), 1);
  EXPECT_EQ(t.sum, 5);
  EXPECT_TRUE(runner.finished());
}

TEST(BackgroundThreadTest, DestructorWaitsForARunningTask) {
  CountTask t;
  t.add = 1;
  {
    BackgroundThread runner;
    ASSERT_EQ(runner.start_thread(), Status::kOk);
    runner.start(&CountTask::run, &t);
  }
  EXPECT_EQ(t.calls.load(), 1);
}

}  // namespace
}  // namespace deeptam
