// resize_nearest_f32_reference: nearest-neighbour decimation of a float32 NHWC tensor, out[b,y,x] =
// in[b, fy*y, fx*x] (TF 1.4 resize_nearest, align_corners=false, integer factors). ISA: reference
// (scalar, memcpy per pixel). Every view may be a channel slice (pixel_stride >= C). supports():
// factors (attrs kFactorY, kFactorX) >= 1, fy*(out_h-1) < in_h, fx*(out_w-1) < in_w, equal N and C.
// Workspace: 0 bytes. Values are copied, never requantized (matches lib/kernels/requant.h
// trivially: no rounding happens).
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/layout.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

bool resize_nearest_f32_reference_supports(const KernelCall& call) {
  return resize_nearest_ok(call, /*f32=*/true);
}

size_t resize_nearest_f32_reference_workspace(const KernelCall&) { return 0; }

Status resize_nearest_f32_reference(const KernelCall& call) {
  if (!resize_nearest_ok(call, true)) return Status::kInvalidArgument;
  resize_nearest_run(call);
  return Status::kOk;
}

}  // namespace deeptam
