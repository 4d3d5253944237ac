// concat_s8_reference: channel concat of 2..8 int8 (s8 or u8) NHWC tensors.
// ISA: reference (scalar, memcpy per pixel). Inputs already living in their output slice (zero-copy
// concat) are skipped. Every view may be a channel slice (pixel_stride >= C). supports(): 2..8
// inputs with the output's N, H, W and channel counts adding up to its C; attrs[kAxis] = 3 (or -1);
// identical quantization on every input and the output (the quantizer enforces shared scales).
// Workspace: 0 bytes. Values are copied, never requantized (matches lib/kernels/requant.h
// trivially: no rounding happens).
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/layout.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

bool concat_s8_reference_supports(const KernelCall& call) { return concat_ok(call, /*f32=*/false); }

size_t concat_s8_reference_workspace(const KernelCall&) { return 0; }

Status concat_s8_reference(const KernelCall& call) {
  if (!concat_ok(call, false)) return Status::kInvalidArgument;
  concat_run(call);
  return Status::kOk;
}

}  // namespace deeptam
