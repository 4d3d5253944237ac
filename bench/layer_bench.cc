// See layer_bench.h.
#include "bench/layer_bench.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>

#include <time.h>

#include "deeptam/dispatch.h"
#include "deeptam/model.h"
#include "quant/deeptam_graphs.h"

namespace deeptam {
namespace bench {

#if DEEPTAM_BENCH_HAVE_AVX512VNNI
double vnni_peak_gmacs();  // peak_avx512vnni.cc
#endif
double avx2_peak_gmacs();   // peak_x86.cc
double sse41_peak_gmacs();  // peak_x86.cc

AlignedBuf::AlignedBuf(size_t bytes) : p(nullptr, std::free), n(bytes) {
  p.reset(static_cast<uint8_t*>(std::aligned_alloc(64, (bytes + 63) / 64 * 64 + 64)));
  std::memset(p.get(), 0, (bytes + 63) / 64 * 64 + 64);
}

KernelCall Layer::call(TensorView* in4, TensorView* out1) const {
  in4[0] = x;
  in4[1] = w;
  in4[2] = b;
  in4[3] = rq;
  out1[0] = y;
  KernelCall c;
  c.inputs = in4;
  c.num_inputs = 4;
  c.outputs = out1;
  c.num_outputs = 1;
  c.attrs = attrs;
  return c;
}

namespace {

TensorView make_view(DType t, int n, int h, int w, int c, AlignedBuf* buf) {
  TensorView v;
  v.data = buf->data();
  v.dtype = t;
  v.n = n;
  v.h = h;
  v.w = w;
  v.c = c;
  v.pixel_stride = c;
  return v;
}

void fill_random(AlignedBuf* b, std::mt19937* rng, int lo, int hi) {
  std::uniform_int_distribution<int> d(lo, hi);
  for (size_t i = 0; i < b->n; ++i) {
    b->data()[i] = static_cast<uint8_t>(static_cast<int8_t>(d(*rng)));
  }
}

}  // namespace

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  size_t pos = 0;
  while (pos <= s.size()) {
    const size_t comma = s.find(',', pos);
    const std::string item =
        s.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    if (!item.empty()) out.push_back(item);
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return out;
}

bool collect_layers(const std::string& arch, std::vector<std::unique_ptr<Layer>>* out) {
  quant::NetConfig cfg;
  cfg.arch = arch;
  quant::DtqWriter writer;
  std::string error;
  if (quant::build_network(cfg, quant::zero_weights(), &writer, &error) != Status::kOk) {
    std::fprintf(stderr, "%s: %s\n", arch.c_str(), error.c_str());
    return false;
  }
  quant::ModelBlob blob;
  if (blob.assign(writer, &error) != Status::kOk) {
    std::fprintf(stderr, "%s: %s\n", arch.c_str(), error.c_str());
    return false;
  }
  ModelView m;
  if (ModelView::parse(blob.data(), blob.size(), &m) != Status::kOk) return false;
  std::mt19937 rng(42);
  for (int32_t i = 0; i < m.num_ops(); ++i) {
    const OpInfo op = m.op(i);
    if (op.type != OpType::kConv2d && op.type != OpType::kTConv2d &&
        op.type != OpType::kFullyConnected) {
      continue;
    }
    auto l = std::make_unique<Layer>();
    l->net = arch;
    l->name = op.name;
    l->op = op.type;
    for (int a = 0; a < kMaxOpAttrs; ++a) l->attrs[a] = op.attrs[a];
    const TensorView xv = m.tensor(op.inputs[0]).view();
    const TensorView wv = m.tensor(op.inputs[1]).view();
    const TensorView yv = m.tensor(op.outputs[0]).view();
    const int cout = op.type == OpType::kFullyConnected ? yv.c : wv.n;
    l->xb = std::make_unique<AlignedBuf>(static_cast<size_t>(xv.elements()));
    l->wb = std::make_unique<AlignedBuf>(static_cast<size_t>(wv.elements()));
    l->bb = std::make_unique<AlignedBuf>(static_cast<size_t>(cout) * 4);
    l->rqb = std::make_unique<AlignedBuf>(static_cast<size_t>(cout) * 16);
    l->yb = std::make_unique<AlignedBuf>(static_cast<size_t>(yv.elements()));
    fill_random(l->xb.get(), &rng, -128, 127);
    fill_random(l->wb.get(), &rng, -127, 127);
    l->x = make_view(DType::kS8, xv.n, xv.h, xv.w, xv.c, l->xb.get());
    l->w = make_view(DType::kS8, wv.n, wv.h, wv.w, wv.c, l->wb.get());
    l->b = make_view(DType::kS32, 1, 1, 1, cout, l->bb.get());
    l->rq = make_view(DType::kS32, 1, 1, cout, 4, l->rqb.get());
    l->y = make_view(DType::kS8, yv.n, yv.h, yv.w, yv.c, l->yb.get());
    l->x.quant = QuantParams{&l->x_scale, &l->x_zp, 1, 0};
    l->y.quant = QuantParams{&l->y_scale, &l->y_zp, 1, 0};
    int32_t* bias = reinterpret_cast<int32_t*>(l->bb->data());
    int32_t* rq = reinterpret_cast<int32_t*>(l->rqb->data());
    std::uniform_int_distribution<int32_t> bd(-5000, 5000), md(1 << 30, 0x7fffffff);
    std::uniform_real_distribution<float> sd(0.005f, 0.015f);
    for (int o = 0; o < cout; ++o) {
      bias[o] = bd(rng);
      rq[4 * o] = md(rng);
      rq[4 * o + 1] = -12;
      rq[4 * o + 2] = md(rng);
      rq[4 * o + 3] = -15;
      l->w_scales.push_back(sd(rng));
    }
    l->weight_bytes = static_cast<size_t>(wv.elements());
    if (op.type == OpType::kConv2d) {
      l->macs = yv.elements() * wv.h * wv.w * wv.c;
    } else if (op.type == OpType::kTConv2d) {
      int64_t taps_h = 0, taps_w = 0;
      const int sh = l->attrs[0], sw = l->attrs[1], pt = l->attrs[2], pl = l->attrs[4];
      for (int oy = 0; oy < yv.h; ++oy) {
        for (int u = 0; u < wv.h; ++u) {
          const int t = oy + pt - u;
          taps_h += (t >= 0 && t % sh == 0 && t / sh < xv.h) ? 1 : 0;
        }
      }
      for (int ox = 0; ox < yv.w; ++ox) {
        for (int v = 0; v < wv.w; ++v) {
          const int t = ox + pl - v;
          taps_w += (t >= 0 && t % sw == 0 && t / sw < xv.w) ? 1 : 0;
        }
      }
      l->macs = taps_h * taps_w * wv.n * wv.c;
    } else {
      l->macs = wv.elements();
    }
    out->push_back(std::move(l));
  }
  return true;
}

PreparedKernel::PreparedKernel(const Layer& layer, const KernelEntry& kernel) : kernel_(&kernel) {
  call_ = layer.call(in_, out_);
  if (!kernel.supports(call_)) return;
  const size_t ws = kernel.workspace(call_);
  ws_ = std::make_unique<AlignedBuf>(ws + 64);
  call_.workspace = ws > 0 ? ws_->data() : nullptr;
  call_.workspace_bytes = ws;
  if (kernel.pack_bytes != nullptr && kernel.pack != nullptr) {
    const size_t pb = kernel.pack_bytes(call_);
    if (pb > 0) {
      packed_ = std::make_unique<AlignedBuf>(pb);
      if (kernel.pack(call_, packed_->data()) != Status::kOk) return;
      call_.packed = packed_->data();
    }
  }
  ok_ = kernel.run(call_) == Status::kOk;
}

Status PreparedKernel::run() const { return kernel_->run(call_); }

namespace {

// The calling thread's CPU time (ms) unless DEEPTAM_BENCH_CLOCK=wall. Every timed call runs on
// this one thread (ours, and oneDNN with one OpenMP thread: the master runs the region), and on
// this shared 2-core machine (load average 10-15) wall time mostly measured time spent
// descheduled: one run gave mapping_fb conv0x 80 ms wall for 1.9 ms of work.
bool use_wall_clock() {
  static const bool wall = [] {
    const char* e = std::getenv("DEEPTAM_BENCH_CLOCK");
    return e != nullptr && std::strcmp(e, "wall") == 0;
  }();
  return wall;
}

double now_ms() {
  if (use_wall_clock()) {
    return std::chrono::duration<double, std::milli>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

}  // namespace

const char* timing_clock() { return use_wall_clock() ? "wall" : "thread_cputime"; }

double median_ms_impl(void (*fn)(void*), void* ctx, int min_iters, double min_ms, bool wall) {
  const auto clock = [wall] {
    return wall ? std::chrono::duration<double, std::milli>(
                      std::chrono::steady_clock::now().time_since_epoch())
                      .count()
                : now_ms();
  };
  fn(ctx);  // warm-up
  std::vector<double> t;
  const double start = clock();
  for (;;) {
    const double t0 = clock();
    fn(ctx);
    const double t1 = clock();
    t.push_back(t1 - t0);
    const double total = t1 - start;
    if (static_cast<int>(t.size()) >= min_iters && total >= min_ms) break;
    if (t.size() >= 100000) break;
  }
  std::nth_element(t.begin(), t.begin() + static_cast<std::ptrdiff_t>(t.size() / 2), t.end());
  return t[t.size() / 2];
}

namespace {

// DEEPTAM_BENCH_SKIP_KERNELS=name,name: entries the bench passes over, so that a kernel can be
// timed against the one the table would choose without it (old vs new in one binary).
bool skipped(const char* name) {
  static const std::vector<std::string> skip = [] {
    const char* e = std::getenv("DEEPTAM_BENCH_SKIP_KERNELS");
    return e != nullptr ? split_list(e) : std::vector<std::string>{};
  }();
  return std::find(skip.begin(), skip.end(), name) != skip.end();
}

}  // namespace

const KernelEntry* choose_kernel(const Layer& layer, IsaSet allowed) {
  TensorView in[4], out[1];
  const KernelCall call = layer.call(in, out);
  const KernelList& list = default_kernels().list(layer.op, KernelDomain::kS8);
  for (int32_t i = 0; i < list.count; ++i) {
    const KernelEntry& e = list.entries[i];
    const bool ok_isa = e.isa == Isa::kReference ||
                        (allowed.contains(e.isa) && default_kernels().runnable.contains(e.isa));
    if (ok_isa && !(e.isa != Isa::kReference && skipped(e.name)) && e.supports(call)) return &e;
  }
  return nullptr;
}

double measured_peak_gmacs(Isa isa) {
  if (!default_kernels().runnable.contains(isa) && !host_isa().contains(isa)) return 0.0;
  switch (isa) {
#if DEEPTAM_BENCH_HAVE_AVX512VNNI
    case Isa::kAvx512Vnni:
      return vnni_peak_gmacs();
#endif
    case Isa::kAvx2:
      return avx2_peak_gmacs();
    case Isa::kSse41:
      return sse41_peak_gmacs();
    default:
      return 0.0;
  }
}

double memcpy_gbs(size_t bytes) {
  std::vector<uint8_t> a(bytes, 1), b(bytes, 2);
  double best = 0;
  for (int rep = 0; rep < 20; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    std::memcpy(b.data(), a.data(), bytes);
    __asm__ volatile("" : : "r"(b.data()) : "memory");
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    best = std::max(best, 2.0 * static_cast<double>(bytes) / s * 1e-9);
    std::swap(a, b);
  }
  return best;
}

#if !DEEPTAM_BENCH_HAVE_ONEDNN
bool onednn_available() { return false; }
double onednn_ms(const Layer&, bool, int, double, std::string* note) {
  *note = "oneDNN not built in (install libdnnl-dev and reconfigure)";
  return -1.0;
}
#endif
#if !DEEPTAM_BENCH_HAVE_XNNPACK
bool xnnpack_available() { return false; }
double xnnpack_ms(const Layer&, int, double, std::string* note) {
  *note = "XNNPACK not built in (install libxnnpack-dev libpthreadpool-dev and reconfigure)";
  return -1.0;
}
#endif

}  // namespace bench
}  // namespace deeptam
