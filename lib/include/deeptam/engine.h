// Engine: runs one model over a caller-provided arena. No heap after init; no locks, syscalls
// or clocks in run().
//
//   deeptam::ModelView model;
//   DEEPTAM_RETURN_IF_ERROR(deeptam::ModelView::parse(blob, size, &model));
//   deeptam::ArenaRequirements req;
//   DEEPTAM_RETURN_IF_ERROR(deeptam::required_arena_bytes(model, deeptam::default_kernels(),
//                                                         deeptam::host_isa(), {}, &req));
//   alignas(64) static uint8_t arena[kArenaBytes];          // or one allocation at start-up
//   deeptam::Engine engine;
//   DEEPTAM_RETURN_IF_ERROR(engine.init(model, deeptam::default_kernels(), {arena, sizeof arena}));
//   DEEPTAM_RETURN_IF_ERROR(engine.run(inputs, 1, outputs, 1));
#ifndef DEEPTAM_ENGINE_H_
#define DEEPTAM_ENGINE_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/error.h"
#include "deeptam/isa.h"
#include "deeptam/kernel_abi.h"
#include "deeptam/model.h"
#include "deeptam/status.h"
#include "deeptam/thread_pool.h"

namespace deeptam {

/// A caller-owned byte range.
struct ByteSpan {
  void* data = nullptr;
  size_t bytes = 0;
};
struct ConstByteSpan {
  const void* data = nullptr;
  size_t bytes = 0;
};

struct EngineOptions {
  /// Paths the engine may choose from (intersected with the table's compiled paths).
  /// Default: what this CPU supports. Use IsaSet::of(Isa::kReference) to force the reference.
  IsaSet allowed = IsaSet::all();
  /// When set, `forced` must be supported by the CPU and compiled (else kUnsupported), and only
  /// `forced` and the reference fallback are used.
  bool force_isa = false;
  Isa forced = Isa::kReference;
  /// Zero-copy concats and reshape views. Off only to test that aliasing changes no result.
  bool zero_copy = true;
  /// Threads run() splits each layer over (1..kMaxThreads). The plan depends on it: each
  /// worker of a tiled layer has its own workspace, so required_arena_bytes() is exact for this
  /// count. Results are bit-identical for any count.
  int32_t threads = 1;
  /// The pool that runs them, with num_threads() == threads; required by init() when
  /// threads > 1 (not read by required_arena_bytes()). Not owned; must outlive the engine. One
  /// pool may serve several engines that run one at a time.
  ThreadPool* pool = nullptr;
};

/// Arena bytes one model needs, known before init. All sizes are multiples of `alignment`
/// except total_bytes, which is exact (the high-water mark of a run).
struct ArenaRequirements {
  size_t persistent_bytes = 0;  ///< engine bookkeeping (tensor slots, op plans) + packed_bytes
  size_t packed_bytes = 0;      ///< kernels' init-time packed weights (part of persistent)
  size_t scratch_bytes = 0;     ///< activations and kernel workspaces, planned by lifetime
  size_t init_peak_bytes = 0;   ///< peak during init (planning runs on the stack, so == total)
  size_t total_bytes = 0;       ///< what init() needs: persistent (aligned) + scratch
  size_t alignment = 64;        ///< the arena must start at this alignment
  /// Lower bound for scratch: the largest sum of bytes live at any op (no fragmentation).
  size_t live_lower_bound_bytes = 0;
  int32_t num_buffers = 0;     ///< planned buffers (after aliasing)
  int32_t num_elided_ops = 0;  ///< zero-copy concats / reshapes
};

/// Planner stack usage limits (planning uses fixed arrays on the stack, about 64 KiB).
constexpr int32_t kMaxPlanTensors = 1024;
constexpr int32_t kMaxPlanOps = 512;

/// Computes the arena a model needs with `kernels` restricted to `isa` (the host's, or a
/// board's). Pure: no allocation, no CPU detection. kUnsupported when an op has no kernel or the
/// model exceeds the planner limits; `err` (optional) names the op.
Status required_arena_bytes(const ModelView& model, const KernelTable& kernels, IsaSet isa,
                            const EngineOptions& options, ArenaRequirements* out,
                            ErrorInfo* err = nullptr);

class Engine {
 public:
  /// Plans the model over `arena` and chooses one kernel per op. Returns kMisaligned when the
  /// arena is not 64-byte aligned and kArenaTooSmall (message names the missing byte count)
  /// when it is smaller than required; in both cases nothing has been written to the arena.
  /// `model` and its blob must outlive the engine; so must `kernels`.
  Status init(const ModelView& model, const KernelTable& kernels, ByteSpan arena,
              const EngineOptions& options = {});

  /// Runs every op in order. inputs[i] / outputs[i] are caller buffers for graph input / output
  /// i with exactly io_bytes() bytes (kInvalidArgument otherwise; no op runs). Inputs are only
  /// read. Writes only into the arena and the output buffers. No heap allocation and no lock.
  /// With threads > 1 the pool's workers walk the ops together: each computes its fixed tile
  /// of every tiled layer, and a barrier separates the layers.
  Status run(const ConstByteSpan* inputs, int32_t num_inputs, const ByteSpan* outputs,
             int32_t num_outputs);

  /// Shape, dtype and quantization of graph input / output i (data is null).
  TensorView input_view(int32_t i) const;
  TensorView output_view(int32_t i) const;
  size_t input_bytes(int32_t i) const;
  size_t output_bytes(int32_t i) const;

  int32_t num_ops() const { return num_ops_; }
  /// Threads the engine was planned for (EngineOptions::threads).
  int32_t threads() const { return threads_; }
  /// Workers that compute op i (1 for ops whose kernel does not tile; 0 for elided ops).
  int32_t op_workers(int32_t op) const;
  /// Name of the kernel chosen for op i ("(elided)" for zero-copy ops).
  const char* kernel_name(int32_t op) const;
  /// The view of tensor t as planned (data points into the arena; null for graph IO between
  /// runs and for constants it is the blob). For tests and debugging.
  TensorView tensor_view(int32_t t) const;
  const ArenaRequirements& requirements() const { return req_; }
  /// Last error: status, failing op index (or -1) and a message.
  const ErrorInfo& last_error() const { return error_; }
  int32_t last_error_op() const { return error_op_; }

  /// Implementation detail: the bookkeeping records kept in the arena's persistent region.
  struct TensorSlot;
  struct OpPlan;
  struct RunState;

  /// Implementation detail: worker w's walk over the ops (ThreadPool::run task).
  void run_worker(int32_t worker);

 private:
  KernelCall make_call(const OpInfo& op, TensorView* in, TensorView* out) const;
  Status run_op(int32_t i, int32_t worker, TensorView* in, TensorView* out);

  const ModelView* model_ = nullptr;
  const KernelTable* kernels_ = nullptr;
  uint8_t* arena_ = nullptr;
  TensorSlot* slots_ = nullptr;
  OpPlan* plans_ = nullptr;
  RunState* run_state_ = nullptr;  // in the arena; only with threads_ > 1
  ThreadPool* pool_ = nullptr;
  int32_t threads_ = 1;
  int32_t num_tensors_ = 0;
  int32_t num_ops_ = 0;
  ArenaRequirements req_;
  ErrorInfo error_;
  int32_t error_op_ = -1;
  bool ready_ = false;
};

}  // namespace deeptam

#endif  // DEEPTAM_ENGINE_H_
