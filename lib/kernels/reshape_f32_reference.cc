// reshape_f32_reference: reshape of a float32 tensor: element k of the input in logical NHWC order
// becomes element k of the output. ISA: reference (scalar, memcpy per pixel). Copies only when the
// planner did not alias the output onto the input. Every view may be a channel slice (pixel_stride
// >= C). supports(): same dtype, same element count; an aliased input/output pair must be dense
// (then nothing is copied). Workspace: 0 bytes. Values are copied, never requantized (matches
// lib/kernels/requant.h trivially: no rounding happens).
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/layout.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

bool reshape_f32_reference_supports(const KernelCall& call) {
  return reshape_ok(call, /*f32=*/true);
}

size_t reshape_f32_reference_workspace(const KernelCall&) { return 0; }

Status reshape_f32_reference(const KernelCall& call) {
  if (!reshape_ok(call, true)) return Status::kInvalidArgument;
  if (!reshape_run(call)) return Status::kInvalidArgument;
  return Status::kOk;
}

}  // namespace deeptam
