// Shared code of `deeptam bench --layers` (cli/cmd_bench.cc) and deeptam_kernels_bench
// (bench/kernels_bench.cc): the DeepTAM conv2d / tconv2d / fc layer shapes (from quant/'s graph
// builders) with random data, single-thread kernel timing (median), the int8 peak of each x86
// path measured on the running machine, a memcpy bandwidth, and the optional peers (oneDNN,
// XNNPACK) run in-process on the same shapes. Host-only code (cli/ may allocate and throw).
#ifndef DEEPTAM_BENCH_LAYER_BENCH_H_
#define DEEPTAM_BENCH_LAYER_BENCH_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "deeptam/isa.h"
#include "deeptam/kernel_abi.h"
#include "deeptam/ops.h"
#include "deeptam/tensor.h"
#include "deeptam/thread_pool.h"

namespace deeptam {
namespace bench {

/// 64-byte aligned heap buffer (host tools only).
struct AlignedBuf {
  std::unique_ptr<uint8_t, void (*)(void*)> p{nullptr, nullptr};
  size_t n = 0;
  explicit AlignedBuf(size_t bytes);
  uint8_t* data() const { return p.get(); }
};

/// One conv2d / tconv2d / fc layer of a DeepTAM network, with random s8 data it owns.
struct Layer {
  std::string net, name;
  OpType op = OpType::kInvalid;
  int32_t attrs[kMaxOpAttrs] = {};
  TensorView x, w, b, rq, y;
  int64_t macs = 0;  ///< exact multiply-adds (tconv: taps that land inside the output)
  size_t weight_bytes = 0;
  std::unique_ptr<AlignedBuf> xb, wb, bb, rqb, yb;
  float x_scale = 0.02f, y_scale = 0.05f;
  int32_t x_zp = -3, y_zp = 5;
  std::vector<float> w_scales;  ///< per output channel (for the peers)
  int kh() const { return op == OpType::kFullyConnected ? 1 : w.h; }
  int kw() const { return op == OpType::kFullyConnected ? 1 : w.w; }
  int stride_h() const { return op == OpType::kFullyConnected ? 1 : attrs[attr::kStrideH]; }
  int stride_w() const { return op == OpType::kFullyConnected ? 1 : attrs[attr::kStrideW]; }
  int cout() const { return op == OpType::kFullyConnected ? y.c : w.n; }
  /// A call on the layer's tensors (views stored in the returned object's storage).
  KernelCall call(TensorView* in4, TensorView* out1) const;
};

/// Appends the conv2d / tconv2d / fc layers of `arch` (quant::NetConfig::arch, default size).
/// False with a message on stderr when the network cannot be built.
bool collect_layers(const std::string& arch, std::vector<std::unique_ptr<Layer>>* out);

/// Splits "a,b,c".
std::vector<std::string> split_list(const std::string& s);

/// A kernel prepared for timing on one layer: workspace and (with a pack hook) the packed
/// constants, packed once before timing as Engine::init does.
class PreparedKernel {
 public:
  PreparedKernel(const Layer& layer, const KernelEntry& kernel);
  bool ok() const { return ok_; }
  Status run() const;
  const KernelEntry& kernel() const { return *kernel_; }

 private:
  const KernelEntry* kernel_;
  TensorView in_[4], out_[1];
  KernelCall call_;
  std::unique_ptr<AlignedBuf> ws_, packed_;
  bool ok_ = false;
};

/// Median milliseconds of one call of `fn` over at least `min_iters` calls and `min_ms` total
/// (after one warm-up call), on timing_clock(): the thread's CPU time by default,
/// steady_clock with DEEPTAM_BENCH_CLOCK=wall.
template <class F>
double median_ms(F&& fn, int min_iters, double min_ms);
/// The same over wall time (steady_clock), whatever DEEPTAM_BENCH_CLOCK says: for runs split
/// over threads, whose work the calling thread's CPU time does not see.
template <typename F>
double median_wall_ms(F&& fn, int min_iters, double min_ms);
double median_ms_impl(void (*fn)(void*), void* ctx, int min_iters, double min_ms,
                      bool wall = false);
const char* timing_clock();
template <class F>
double median_ms(F&& fn, int min_iters, double min_ms) {
  return median_ms_impl([](void* c) { (*static_cast<F*>(c))(); }, &fn, min_iters, min_ms);
}
template <typename F>
double median_wall_ms(F&& fn, int min_iters, double min_ms) {
  return median_ms_impl([](void* c) { (*static_cast<F*>(c))(); }, &fn, min_iters, min_ms, true);
}

/// The kernel the planner would choose for this layer among paths `allowed` (and the host):
/// the first supporting entry of the default table, or null. Port entries named in
/// DEEPTAM_BENCH_SKIP_KERNELS (comma-separated) are passed over (old kernel vs new, one binary).
const KernelEntry* choose_kernel(const Layer& layer, IsaSet allowed);

/// Measured int8 MAC peak (GMAC/s) of one core for a path: AVX-512 VNNI = vpdpbusd zmm chains
/// (64 MACs each), AVX2 = vpmaddwd ymm + vpaddd (16 MACs), SSE4.1 = pmaddwd xmm + paddd (8).
/// 0 when the path is not compiled into the bench or the host lacks it. Best of several runs.
double measured_peak_gmacs(Isa isa);

/// Core clock (GHz) measured now: a chain of dependent integer adds (x86; 0 elsewhere).
/// measured_peak_gmacs(kAvx512Vnni) / (64 * clock_ghz()) is vpdpbusd zmm per cycle (2 on
/// cores with two 512-bit VNNI ports, e.g. Sapphire Rapids).
double clock_ghz();

/// memcpy bandwidth (read + write GB/s) on `bytes`, best of 20.
double memcpy_gbs(size_t bytes);

/// Peers, in-process, single thread, same shape and data. Milliseconds (median), or a negative
/// value when the peer is not built in or does not support the layer; `note` says how it ran
/// (e.g. "per-channel", "per-tensor").
bool onednn_available();
double onednn_ms(const Layer& layer, bool int8, int min_iters, double min_ms, std::string* note);
bool xnnpack_available();
double xnnpack_ms(const Layer& layer, int min_iters, double min_ms, std::string* note);

/// `deeptam bench --e2e` (e2e_bench.cc): whole-network int8 Engine runs of the tracking and
/// mapping networks vs oneDNN fp32 (and s8) on their conv / tconv / fc layers, single thread,
/// per network and per tracking frame / mapping keyframe; with `pool` (> 1 thread) also the same
/// engines threaded over it, interleaved. Prints a table (or one JSON object); an error is
/// printed where it happens.
Status run_e2e(bool json, int rounds, double min_ms, ThreadPool* pool = nullptr);

}  // namespace bench
}  // namespace deeptam

#endif  // DEEPTAM_BENCH_LAYER_BENCH_H_
