// The kernel ABI: how the executor calls a kernel, and how kernels are registered in tables.
// Port translation units include this header, lib/kernels/params/*.h and lib/kernels/requant.h
// only; everything here is types and constants (no external-linkage inline code).
#ifndef DEEPTAM_KERNEL_ABI_H_
#define DEEPTAM_KERNEL_ABI_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/isa.h"
#include "deeptam/ops.h"
#include "deeptam/status.h"
#include "deeptam/tensor.h"

namespace deeptam {

/// Everything one op invocation sees. Input views are read-only; output views are written.
/// During planning (supports / workspace queries) the data pointers of activations are null.
struct KernelCall {
  const TensorView* inputs = nullptr;
  int32_t num_inputs = 0;
  const TensorView* outputs = nullptr;
  int32_t num_outputs = 0;
  const int32_t* attrs = nullptr;  ///< kMaxOpAttrs words, meaning per op (lib/ops/<op>.cc)
  void* workspace = nullptr;       ///< 64-byte aligned scratch of workspace() bytes, or null
  size_t workspace_bytes = 0;
  /// 64-byte aligned constant data the kernel's pack() prepared at init (e.g. weights in its
  /// register-tile order), or null when the kernel has no pack step. Read-only during run().
  const void* packed = nullptr;
  /// The tile of the output this call computes: work units [tile_begin, tile_end) of the
  /// kernel's tiles() count (clamped to it; the default is the whole output). The engine splits
  /// a layer over threads by giving each worker one contiguous range, so a unit's bytes must
  /// not depend on which range holds it.
  int32_t tile_begin = 0;
  int32_t tile_end = INT32_MAX;
  /// Stage kernels only (KernelTable::stage): the stage's argument block, whose type the
  /// stage's params header defines (lib/kernels/params/<stage>.h); null for graph ops.
  const void* args = nullptr;
};

using KernelFn = Status (*)(const KernelCall& call);
/// True when the kernel handles this call's shapes, dtypes and attributes.
using KernelSupportsFn = bool (*)(const KernelCall& call);
/// Scratch bytes the kernel needs for this call (0 for none). Pure function of shapes/attrs.
using KernelWorkspaceFn = size_t (*)(const KernelCall& call);
/// Bytes of packed constant data the kernel wants for this call (0 for none). Pure.
using KernelPackBytesFn = size_t (*)(const KernelCall& call);
/// Fills `packed` (pack_bytes() bytes, 64-byte aligned, in the arena's persistent region) from
/// the call's constant inputs. Runs once, at Engine::init; activations are null then.
using KernelPackFn = Status (*)(const KernelCall& call, void* packed);
/// Number of independent work units of a call's output (e.g. output rows over the batch, or
/// blocks of output channels), for KernelCall::tile_begin / tile_end. Pure function of shapes.
using KernelTilesFn = int32_t (*)(const KernelCall& call);

/// One implementation of one op: `<op>_<dtype>[_<variant>]_<isa>`.
struct KernelEntry {
  const char* name;
  Isa isa;
  KernelSupportsFn supports;
  KernelWorkspaceFn workspace;
  KernelFn run;
  KernelPackBytesFn pack_bytes = nullptr;  ///< optional: init-time weight packing
  KernelPackFn pack = nullptr;             ///< set together with pack_bytes
  /// Optional: the kernel computes any tile of its output (KernelCall::tile_begin / tile_end),
  /// each worker in its own workspace. Null: the whole output, on one thread.
  KernelTilesFn tiles = nullptr;
};

/// Entries of one (op, domain) in preference order; the reference entry is last and accepts
/// every valid call.
struct KernelList {
  const KernelEntry* entries = nullptr;
  int32_t count = 0;
};

/// Arithmetic domain of an op: float32 when its first input and first output are f32, else the
/// integer domain (s8 kernels also own quantize/dequantize and s8 -> f32 heads).
enum class KernelDomain : uint8_t { kS8 = 0, kF32 = 1 };
constexpr int kNumDomains = 2;

/// Hot loops of lib's own stages that are not graph ops. Their entries are ordinary
/// KernelEntry rows, listed and chosen like op kernels; run() reads KernelCall::args.
enum class StageKernel : uint8_t {
  kCostVolumeRow = 0,  ///< the mapper's cost-volume sampling row (params/cost_volume_row.h)
  kCount
};
constexpr int kNumStageKernels = static_cast<int>(StageKernel::kCount);

/// All kernels available to an engine, indexed by op type and domain, and the stage kernels.
/// Built once (constexpr or static) by ports/cpu; the engine never copies it.
struct KernelTable {
  KernelList lists[static_cast<int>(OpType::kCount)][kNumDomains];
  KernelList stages[kNumStageKernels];  ///< preference order, the reference last
  IsaSet compiled;                      ///< paths this table holds kernels for
  IsaSet runnable;  ///< compiled paths this machine executes (what Engine::init may choose)

  const KernelList& list(OpType op, KernelDomain d) const {
    return lists[static_cast<int>(op)][static_cast<int>(d)];
  }
  const KernelList& stage(StageKernel s) const { return stages[static_cast<int>(s)]; }
};

}  // namespace deeptam

#endif  // DEEPTAM_KERNEL_ABI_H_
