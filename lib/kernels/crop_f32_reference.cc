// crop_f32_reference: crop of a float32 NHWC tensor, out[b,y,x] = in[b, y + oy, x + ox].
// ISA: reference (scalar, memcpy per pixel).
// Every view may be a channel slice (pixel_stride >= C). supports(): output N and C equal the
// input's, offsets (attrs kOffsetY, kOffsetX) >= 0 and the window inside the input. Workspace: 0
// bytes. Values are copied, never requantized (matches lib/kernels/requant.h trivially: no rounding
// happens).
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/layout.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

bool crop_f32_reference_supports(const KernelCall& call) { return crop_ok(call, /*f32=*/true); }

size_t crop_f32_reference_workspace(const KernelCall&) { return 0; }

Status crop_f32_reference(const KernelCall& call) {
  if (!crop_ok(call, true)) return Status::kInvalidArgument;
  crop_run(call);
  return Status::kOk;
}

}  // namespace deeptam
