// ISA-neutral plumbing shared by the ARM conv/tconv/fc TUs (neon and neon_dot): 64-byte alignment,
// the plan-time zero-point check, and the conv/tconv supports/workspace/pack_bytes/pack/run bodies.
//
// Contains no intrinsics and includes no SIMD header, so it compiles to the same code under
// every ARM ISA flag. Everything has internal linkage (anonymous namespace, docs/style.md 2.1):
// each TU gets its own copy, nothing can be merged across ISAs by the linker. The per-kernel pieces
// (accepts, layout, pack, run_typed) are passed in by the including TU.
#ifndef DEEPTAM_PORTS_ARM_CONV_S8_ENTRY_ARM_H_
#define DEEPTAM_PORTS_ARM_CONV_S8_ENTRY_ARM_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/conv.h"

namespace deeptam {
namespace ports {
namespace arm_entry {
namespace {

inline size_t align64(size_t v) { return (v + 63) & ~size_t{63}; }

inline bool zero_points_ok(const TensorView& x) {
  const QuantParams& q = x.quant;
  if (q.zero_point == nullptr) return false;
  const int32_t lo = x.dtype == DType::kU8 ? 0 : -128;
  for (int32_t c = 0; c < q.count; ++c) {
    if (q.zero_point[c] < lo || q.zero_point[c] > lo + 255) return false;
  }
  return true;
}

template <typename Accepts>
inline bool conv_supports(const KernelCall& call, Accepts accepts) {
  ConvGeometry g;
  return accepts(call, &g);
}

// Scratch plus room to pack into when the caller did not run the init-time pack step.
template <typename Accepts, typename MakeLayout>
inline size_t conv_workspace(const KernelCall& call, Accepts accepts, MakeLayout layout) {
  ConvGeometry g;
  if (!accepts(call, &g)) return 0;
  return layout(g).total;
}

template <typename Accepts, typename MakeLayout>
inline size_t conv_pack_bytes(const KernelCall& call, Accepts accepts, MakeLayout layout) {
  ConvGeometry g;
  if (!accepts(call, &g)) return 0;
  return layout(g).packed;
}

template <typename Accepts, typename MakeLayout, typename Pack>
inline Status conv_pack(const KernelCall& call, void* packed, Accepts accepts, MakeLayout layout,
                        Pack pack) {
  ConvGeometry g;
  if (!accepts(call, &g) || packed == nullptr) return Status::kInvalidArgument;
  if (call.inputs[1].data == nullptr || call.inputs[2].data == nullptr ||
      call.inputs[3].data == nullptr) {
    return Status::kInvalidArgument;
  }
  if ((reinterpret_cast<uintptr_t>(packed) & 63u) != 0) return Status::kMisaligned;
  pack(call, g, layout(g), static_cast<uint8_t*>(packed));
  return Status::kOk;
}

template <typename Accepts, typename MakeLayout, typename Pack, typename RunU8, typename RunS8>
inline Status conv_run(const KernelCall& call, Accepts accepts, MakeLayout layout, Pack pack,
                       RunU8 run_u8, RunS8 run_s8) {
  ConvGeometry g;
  if (!accepts(call, &g)) return Status::kInvalidArgument;
  const auto l = layout(g);
  const uint8_t* pk = static_cast<const uint8_t*>(call.packed);
  const size_t need = pk != nullptr ? l.scratch : l.total;
  if (call.workspace == nullptr || call.workspace_bytes < need) return Status::kInvalidArgument;
  if ((reinterpret_cast<uintptr_t>(call.workspace) & 63u) != 0 ||
      (reinterpret_cast<uintptr_t>(pk) & 63u) != 0) {
    return Status::kMisaligned;
  }
  uint8_t* ws = static_cast<uint8_t*>(call.workspace);
  if (pk == nullptr) {  // no init-time pack: pack behind the scratch region, every run
    pack(call, g, l, ws + l.scratch);
    pk = ws + l.scratch;
  }
  if (call.inputs[0].dtype == DType::kU8) {
    run_u8(call, g, l, pk, ws);
  } else {
    run_s8(call, g, l, pk, ws);
  }
  return Status::kOk;
}

}  // namespace
}  // namespace arm_entry
}  // namespace ports
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_ARM_CONV_S8_ENTRY_ARM_H_
