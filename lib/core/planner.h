// Memory planner: kernel choice per op, zero-copy aliasing (concat slices, reshape views),
// tensor lifetimes and greedy-by-size offsets. Runs on fixed arrays (no heap), shared by
// required_arena_bytes() and Engine::init() so both report the same numbers.
#ifndef DEEPTAM_LIB_CORE_PLANNER_H_
#define DEEPTAM_LIB_CORE_PLANNER_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/engine.h"
#include "deeptam/kernel_abi.h"
#include "deeptam/model.h"

namespace deeptam {
namespace internal {

/// Where a tensor's bytes live.
enum class Storage : uint8_t {
  kArena = 0,  ///< planned offset in the scratch region
  kConstant,   ///< in the model blob (read-only)
  kInput,      ///< caller's input buffer io_index
  kOutput,     ///< caller's output buffer io_index
};

struct PlanTensor {
  int32_t parent = -1;           ///< aliasing: tensor whose bytes contain this one, or -1
  int64_t offset_in_parent = 0;  ///< bytes
  bool is_slice = false;         ///< a channel slice of a zero-copy concat
  bool has_views = false;        ///< a reshape view aliases it
  // Resolved (after aliasing) fields:
  int32_t root = -1;
  int64_t offset_in_root = 0;  ///< bytes
  int32_t pixel_stride = 1;    ///< elements (the root's channel count)
  Storage storage = Storage::kArena;
  int32_t io_index = -1;
  // Root-only fields:
  int32_t first = -1, last = -1;  ///< op lifetime [first, last]
  size_t bytes = 0;
  int64_t offset = -1;  ///< in the scratch region; -1 when not planned
};

struct PlanOp {
  const KernelEntry* kernel = nullptr;  ///< null when elided
  bool elided = false;
  size_t workspace_bytes = 0;   ///< all workers together: workers * workspace_stride (or one)
  size_t workspace_stride = 0;  ///< bytes from one worker's workspace to the next's
  int64_t workspace_offset = -1;
  int32_t tiles = 1;    ///< the kernel's work units (1 when it does not tile)
  int32_t workers = 1;  ///< threads that run it: min(EngineOptions::threads, tiles)
  size_t pack_bytes = 0;
  int64_t pack_offset = -1;  ///< from the start of the arena (persistent region)
};

struct Plan {
  int32_t num_tensors = 0;
  int32_t num_ops = 0;
  PlanTensor tensors[kMaxPlanTensors];
  PlanOp ops[kMaxPlanOps];
  ArenaRequirements req;
};

/// Persistent bytes of an engine for a model with these counts (bookkeeping in the arena; with
/// threads > 1 also the state the workers share during run()).
size_t persistent_bytes(int32_t num_tensors, int32_t num_ops, int32_t threads);

/// The view of tensor `t` with planned strides; data is null for activations (resolved later).
TensorView planned_view(const ModelView& model, const Plan& plan, int32_t t);

/// The call of `op` over the views `in` and `out` (which must outlive the call).
KernelCall op_call(const OpInfo& op, const TensorView* in, const TensorView* out);

/// The kernel of `call` from `list`: the first entry whose ISA is in `isa` (the reference is
/// always allowed) and, with options.force_isa, equals options.forced, and whose supports()
/// accepts the call; null when none does. The one selection rule of op and stage kernels.
const KernelEntry* choose_entry(const KernelList& list, IsaSet isa, const EngineOptions& options,
                                const KernelCall& call);

/// Builds the full plan. `isa` is the set kernels may come from (already intersected with
/// what the caller allows).
Status make_plan(const ModelView& model, const KernelTable& kernels, IsaSet isa,
                 const EngineOptions& options, Plan* plan, ErrorInfo* err);

}  // namespace internal
}  // namespace deeptam

#endif  // DEEPTAM_LIB_CORE_PLANNER_H_
