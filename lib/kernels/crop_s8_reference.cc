// crop_s8_reference: crop of an int8 (s8 or u8) NHWC tensor, out[b,y,x] = in[b, y + oy, x + ox].
// ISA: reference (scalar, memcpy per pixel).
// Every view may be a channel slice (pixel_stride >= C). supports(): output N and C equal the
// input's, offsets (attrs kOffsetY, kOffsetX) >= 0 and the window inside the input; identical
// quantization on input and output. Workspace: 0 bytes. Values are copied, never requantized
// (matches lib/kernels/requant.h trivially: no rounding happens).
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/layout.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

bool crop_s8_reference_supports(const KernelCall& call) { return crop_ok(call, /*f32=*/false); }

size_t crop_s8_reference_workspace(const KernelCall&) { return 0; }

Status crop_s8_reference(const KernelCall& call) {
  if (!crop_ok(call, false)) return Status::kInvalidArgument;
  crop_run(call);
  return Status::kOk;
}

}  // namespace deeptam
