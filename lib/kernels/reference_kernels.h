// The reference kernels of lib/kernels (ISA `reference`): scalar, written for clarity, the
// normative oracle of every port (docs/style.md 2.7). One .cc file per kernel, named after it.
// Each kernel `K` comes with `K_supports` (true when it handles the call) and `K_workspace`
// (scratch bytes; 0 for every reference kernel). Kernels return kInvalidArgument when called
// with a call their `_supports` rejects, else kOk.
#ifndef DEEPTAM_LIB_KERNELS_REFERENCE_KERNELS_H_
#define DEEPTAM_LIB_KERNELS_REFERENCE_KERNELS_H_

#include <cstddef>

#include "deeptam/kernel_abi.h"

namespace deeptam {

/// The reference entry of (op, domain) as a one-entry list, as the op file registers it
/// (lib/ops/<op>.cc, looked up in lib/ops/registry.cc); an empty list when the op has no kernel
/// in that domain (e.g. dequantize in kF32). The entries are static constants.
KernelList reference_kernels(OpType op, KernelDomain domain);

/// The reference entry of a stage kernel (deeptam/kernel_abi.h StageKernel) as a one-entry list.
KernelList reference_stage_kernels(StageKernel stage);

/// The domain of a call by the rule of deeptam/kernel_abi.h: kF32 when the first input and
/// the first output are f32, else kS8.
KernelDomain kernel_domain(const KernelCall& call);

/// A table entry of reference kernel `name` (with name_supports and name_workspace).
#define DEEPTAM_REF_ENTRY(name) \
  { #name, Isa::kReference, name##_supports, name##_workspace, name }
/// The same for a kernel that computes any tile of its output (deeptam/kernel_abi.h).
#define DEEPTAM_REF_TILED_ENTRY(name, tiles) \
  { #name, Isa::kReference, name##_supports, name##_workspace, name, nullptr, nullptr, tiles }

#define DEEPTAM_DECLARE_KERNEL(name)               \
  bool name##_supports(const KernelCall& call);    \
  size_t name##_workspace(const KernelCall& call); \
  Status name(const KernelCall& call)

DEEPTAM_DECLARE_KERNEL(conv2d_s8_reference);
DEEPTAM_DECLARE_KERNEL(conv2d_f32_reference);
DEEPTAM_DECLARE_KERNEL(tconv2d_s8_reference);
DEEPTAM_DECLARE_KERNEL(tconv2d_f32_reference);
DEEPTAM_DECLARE_KERNEL(fc_s8_reference);
DEEPTAM_DECLARE_KERNEL(fc_f32_reference);
DEEPTAM_DECLARE_KERNEL(add_s8_reference);
DEEPTAM_DECLARE_KERNEL(add_f32_reference);
DEEPTAM_DECLARE_KERNEL(concat_s8_reference);
DEEPTAM_DECLARE_KERNEL(concat_f32_reference);
DEEPTAM_DECLARE_KERNEL(crop_s8_reference);
DEEPTAM_DECLARE_KERNEL(crop_f32_reference);
DEEPTAM_DECLARE_KERNEL(resize_nearest_s8_reference);
DEEPTAM_DECLARE_KERNEL(resize_nearest_f32_reference);
DEEPTAM_DECLARE_KERNEL(abs_tanh_s8_reference);
DEEPTAM_DECLARE_KERNEL(abs_tanh_f32_reference);
DEEPTAM_DECLARE_KERNEL(softmax_s8_reference);
DEEPTAM_DECLARE_KERNEL(softmax_f32_reference);
DEEPTAM_DECLARE_KERNEL(soft_argmin_s8_reference);
DEEPTAM_DECLARE_KERNEL(soft_argmin_f32_reference);
DEEPTAM_DECLARE_KERNEL(quantize_s8_reference);
DEEPTAM_DECLARE_KERNEL(dequantize_s8_reference);
DEEPTAM_DECLARE_KERNEL(reshape_s8_reference);
DEEPTAM_DECLARE_KERNEL(reshape_f32_reference);
DEEPTAM_DECLARE_KERNEL(cost_volume_row_reference);

#undef DEEPTAM_DECLARE_KERNEL

}  // namespace deeptam

#endif  // DEEPTAM_LIB_KERNELS_REFERENCE_KERNELS_H_
