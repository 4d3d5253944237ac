// ARM performance model: projected time of a DeepTAM model (per op, per network, per tracking
// frame and per mapped keyframe) on a Cortex-A board, from the static throughput of our own
// ARM inner loops (llvm-mca 19 on the aarch64 GCC -O3 code of ports/arm, docs/performance-arm.md)
// with a DRAM roofline. Shared by `deeptam bench --project`, `deeptam simulate` and
// examples/simulate_board.cc. Host side: allocates freely, no exception escapes.
//
// Per conv2d / tconv2d op the model counts what the kernel executes, not the nominal MACs: the
// register tile (4 px x 16 oc for neon_dot, 8 px x 8 oc for neon) over ceil(Wo / px) tiles per
// output row and ceil(Cout / oc) channel blocks, K = kw * Cin padded to a multiple of 4 per kernel
// row (main iterations of 16 K, tail iterations of 4 K), and the requantization epilogue per
// pixel. tconv2d runs per output phase (sh * sw phases of (kh / sh) x (kw / sw) taps).
// fc2d streams 16 inputs x 4 rows per iteration. Every op's time is
// max(compute, bytes moved / DRAM bandwidth) (a roofline with the board's sustained single-core
// bandwidth; data that stays in cache makes the memory term an over-estimate).
// Every conv2d / tconv2d / fc is priced at the int8 loops' rates (the board runs int8 models; a
// float32 op of a mixed-precision model would be slower than projected).
#ifndef DEEPTAM_HOST_PERF_MODEL_PERF_MODEL_H_
#define DEEPTAM_HOST_PERF_MODEL_PERF_MODEL_H_

#include <cstdint>
#include <string>
#include <vector>

#include "deeptam/isa.h"
#include "deeptam/model.h"
#include "deeptam/status.h"
#include "deeptam/tracking/tracker.h"

namespace deeptam {
namespace perf {

/// Static cycles of the inner loops of one ARM kernel family on one core (llvm-mca, see the
/// table in perf_model.cc for how each figure was obtained).
struct LoopTiming {
  Isa isa = Isa::kReference;  ///< kNeonDot or kNeon: the path the board runs
  int32_t tile_px = 0;        ///< output pixels per register tile
  int32_t tile_oc = 0;        ///< output channels per register tile
  /// Channels per group where a block computes only its live groups (the last block of a layer
  /// whose Cout is not a multiple of tile_oc); 0: every block computes tile_oc channels.
  int32_t oc_group = 0;
  int32_t k_main = 0;  ///< K elements per main-loop iteration
  int32_t k_tail = 0;  ///< K elements per tail iteration (K % k_main, in steps of k_tail)
  /// Per block of g groups, at [g - 1] (oc_group == 0: [0] only, the whole tile): cycles per
  /// main-loop and tail iteration, and to requantize and store one pixel.
  double main_cycles[4] = {};
  double tail_cycles[4] = {};
  double epilogue_cycles_px[4] = {};
  int32_t fc_inputs = 0, fc_rows = 0;  ///< fc iteration: inputs x output rows
  double fc_cycles = 0;                ///< cycles per fc iteration
};

/// A kernel class and its what-if speed factor (Board::speedups).
struct KernelSpeedup {
  std::string kernel_class;
  double factor = 1;
};

/// One board profile: the core's clock and loop timings, memory system and RAM.
struct Board {
  const char* name = "";     ///< cortex-a76 | cortex-a72 | cortex-a55
  const char* example = "";  ///< a board with this core (where the clock / DRAM figures come from)
  const char* mca_cpu = "";  ///< llvm-mca -mcpu used for the loop timings
  double ghz = 0;            ///< core clock
  double dram_gbs = 0;       ///< sustained single-core DRAM bandwidth (read + write), GB/s
  int64_t ram_mb = 0;        ///< RAM of the board
  int64_t budget_mb = 0;     ///< default memory budget of the application (--mem)
  LoopTiming loops;
  // Assumed (not derived from llvm-mca): see docs/performance-arm.md "Assumptions".
  double bytes_per_cycle = 16;    ///< copies and element-wise passes in cache (one q load+store)
  double elementwise_cycles = 1;  ///< per element of add / quantize / dequantize / abs_tanh
  double softmax_cycles = 8;      ///< per element of softmax / soft_argmin (table exp + sums)
  /// Cost volume, per label, pixel and frame: the NEON sampling row (cost_volume_row_neon,
  /// llvm-mca, narrow band) and the scalar rest (box filter, confidence, aggregation; assumed).
  double cost_volume_row_cycles = 46.8;
  double cost_volume_rest_cycles = 10.2;
  /// Per pixel of a tracking level on one core, all of build_tracking_input (decimation, three
  /// keyframe renderings, packing): the host's measured cycles (bench/tracking_input_bench.cc)
  /// scaled by the core's scalar speed against the host (assumed; docs/performance-arm.md
  /// "Tracking inputs"). The input quantization and the valid-pixel count are not in it.
  double tracking_input_cycles = 202;
  // The engine's thread pool (docs/core.md "Threads"): `threads` workers split every conv2d /
  // tconv2d by output rows and every fc by blocks of 16 channels (the slowest worker's share
  // counts), and the cost volumes by rows; other ops and the tracking inputs stay on one core.
  int32_t cores = 4;           ///< cores of the board
  int32_t threads = 1;         ///< workers of the pool (1..cores); 1: the single-core model
  double dram_total_gbs = 12;  ///< sustained DRAM bandwidth of all cores together, GB/s (assumed)
  double barrier_us = 1.0;     ///< one barrier between two threaded layers, microseconds (assumed)
  /// What-if speed-ups by kernel class (kernel_class()): the compute cycles of every op of that
  /// class are divided by `factor` (a new kernel measured `factor` x faster than the one the
  /// loop table describes). Empty: the loop table as it is.
  std::vector<KernelSpeedup> speedups;
};

/// `cores` of the board's `of` cores as a board of their own: a pool of `cores` workers, and the
/// shared DRAM bandwidth in proportion (the other cores stream at the same time: tracking and
/// mapping side by side in `deeptam simulate`).
Board partition(const Board& board, int32_t cores, int32_t of);

/// The built-in boards (cortex-a76, cortex-a72, cortex-a55), and lookup by name (nullptr if
/// unknown).
const std::vector<Board>& boards();
const Board* find_board(const std::string& name);
/// "cortex-a76, cortex-a72, cortex-a55" (for error messages).
std::string board_names();

/// One layer as the model sees it: enough to count tiles, K and bytes.
struct LayerShape {
  OpType op = OpType::kInvalid;
  std::string name;
  int32_t h = 0, w = 0, cin = 0;     ///< input (NHWC, batch 1; fc: the flattened length in cin)
  int32_t ho = 0, wo = 0, cout = 0;  ///< output
  int32_t kh = 1, kw = 1, sh = 1, sw = 1;
  int32_t inputs = 1;                                     ///< add: summands
  int32_t in_bytes_per_elem = 1, out_bytes_per_elem = 1;  ///< 1 (s8/u8) or 4 (f32)
  int64_t weight_bytes = 0;
};

/// The kernel class of a layer, the key of Board::speedups: conv_cout_le4 (a conv2d with <= 4
/// output channels), conv_cin_le4 (<= 4 input channels), conv (every other conv2d), tconv, fc,
/// and for the other ops their op name (add, softmax, ...). Two work items outside the networks
/// have their own: tracking_input and cost_volume.
std::string kernel_class(const LayerShape& layer);
/// The names kernel_class() can return (for --project-kernel's help and checks).
const std::vector<std::string>& kernel_classes();
/// factor of `kernel_class` in board.speedups (1 when absent).
double speedup_of(const Board& board, const std::string& kernel_class);

struct OpProjection {
  LayerShape shape;
  std::string kernel_class;
  int64_t macs = 0;       ///< nominal MACs (model_stats' count)
  int64_t tile_macs = 0;  ///< MACs the tiles execute (padding of tiles and K included)
  double compute_ms = 0;
  double memory_ms = 0;
  double ms = 0;  ///< max(compute_ms, memory_ms)
};

struct NetProjection {
  std::string name;
  std::vector<OpProjection> ops;
  int64_t macs = 0;
  double ms = 0;
};

/// The shapes of a model's ops (batch 1). as_int8: price every activation as 1 byte (a float
/// graph standing in for its int8 model; the int8 model's graph-edge quantize / dequantize ops
/// are then missing). kInvalidArgument for an op it cannot read.
Status layers_of_model(const ModelView& model, bool as_int8, std::vector<LayerShape>* out,
                       std::string* error);

/// One op on `board` with board.threads workers (1: single core).
OpProjection project_layer(const LayerShape& layer, const Board& board);
/// Every op of `layers` (or of `model`); the sum in ms.
NetProjection project_layers(const std::string& name, const std::vector<LayerShape>& layers,
                             const Board& board);
Status project_model(const std::string& name, const ModelView& model, bool as_int8,
                     const Board& board, NetProjection* out, std::string* error);

/// MAC-equivalents of one cost volume: 34 per label, pixel and frame (docs/mapping.md "Cost
/// rows": projection 12, sampling 12, difference 3, box 4, confidence 2, aggregation 1).
int64_t cost_volume_mac_eq(int32_t labels, int32_t width, int32_t height, int32_t frames);
/// labels x width x height x frames x (cost_volume_row_cycles + cost_volume_rest_cycles).
double cost_volume_ms(const Board& board, int32_t labels, int32_t width, int32_t height,
                      int32_t frames);
/// Share of one level's single-core input time that the slowest of `threads` workers takes (1
/// at one thread): the renderings, the current image's decimation and the packing split by rows
/// over the pool (lib/geometry/tracking_input.cc), the key decimations stay on the calling thread.
double tracking_input_share(int32_t threads);
/// Per-pass work of the tracker outside the networks: the tracking inputs of the levels run
/// (level 3 at W x H, level 2 at W/2 x H/2, level 1 at W/4 x H/4; the first `levels` of them)
/// on board.threads workers, one pool run with two barriers per level.
double tracking_input_ms(const Board& board, int32_t width, int32_t height, int32_t levels = 3);

/// Tracking frame: the first `levels_run` levels (`iterations` passes) plus their inputs.
struct TrackingProjection {
  NetProjection levels[3];
  double input_ms = 0;
  int32_t iterations = 1;
  int32_t levels_run = 3;
  double ms = 0;  ///< iterations * (levels run + inputs)
};
/// One mapped keyframe: fixed band, nb_iterations x (narrow band + refinement), and the cost
/// volumes (cost_volumes of them at labels x cv_width x cv_height x frames).
struct KeyframeProjection {
  NetProjection fb, nb, refine;
  int32_t nb_iterations = 0;
  int32_t cost_volumes = 0;
  double cost_volume_ms = 0;  ///< all of them
  double ms = 0;
};
TrackingProjection project_tracking(const NetProjection levels[3], const Board& board,
                                    int32_t width, int32_t height, int32_t iterations,
                                    int32_t levels_run = 3);
KeyframeProjection project_keyframe(const NetProjection& fb, const NetProjection& nb,
                                    const NetProjection& refine, const Board& board,
                                    int32_t nb_iterations, int32_t cost_volumes, int32_t labels,
                                    int32_t cv_width, int32_t cv_height, int32_t frames);

/// The edge default model's configuration: width 0.5 of every network, the original 32 labels at
/// the full 320x240 cost volume over 10 frames, the tracker's default passes, 3 narrow-band
/// iterations. `deeptam bench --project --project-model` takes width, labels, levels and narrow
/// band from the model's files instead.
struct EdgeConfig {
  double width = 0.5;
  int32_t labels = 32;
  int32_t frames = 10;
  int32_t tracking_levels = 3;  ///< levels the tracker runs (a coarse model: fewer)
  int32_t iterations = tracking::kDefaultPasses;
  int32_t nb_iterations = 3;
  int32_t width_px = 320, height_px = 240;
  /// int8 mapping: one cost volume for the fixed band, two per narrow-band iteration (NB and
  /// refinement each take their own fixed-point volume, lib/mapping/mapper.cc).
  int32_t cost_volumes() const { return 1 + 2 * nb_iterations; }
};

/// Real-time replay at a camera rate: a frame that arrives while the board is still busy with
/// an earlier one is dropped (no queue); the next frame that finds the board idle is processed.
class RealTimeReplay {
 public:
  explicit RealTimeReplay(double camera_hz = 30.0) : period_ms_(1000.0 / camera_hz) {}
  /// Frame n (0-based arrival count) arrives at n * period: true if the board is idle then
  /// (call processed() with its cost), false if it is dropped.
  bool arrives(int64_t n);
  /// The board works `ms` on the frame accepted by the last arrives().
  void processed(double ms);
  int64_t frames() const { return frames_; }
  int64_t dropped() const { return dropped_; }
  int64_t processed_frames() const { return frames_ - dropped_; }
  double max_latency_ms() const { return max_latency_; }
  double mean_latency_ms() const;  ///< arrival to result of the processed frames
  /// Processed frames per second of camera time (frames * period).
  double fps() const;

 private:
  double period_ms_;
  double now_ms_ = 0, busy_until_ms_ = 0, latency_sum_ = 0, max_latency_ = 0;
  int64_t frames_ = 0, dropped_ = 0;
};

}  // namespace perf
}  // namespace deeptam

#endif  // DEEPTAM_HOST_PERF_MODEL_PERF_MODEL_H_
