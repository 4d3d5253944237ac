// conv2d_s8_cout4_sse41: 2-D convolution with 1-4 output channels, int8 in/out, SSE4.1. Same
// contract as conv2d_s8_reference; the reduction runs along the 4 int32 lanes
// (conv_s8_cout4_x86.h). Layouts: x NHWC s8 or u8 (pixel_stride >= Cin), per-tensor or per-channel
// zero points; weights OHWI s8; bias s32 [Cout]; requant s32 [Cout, 4]; y NHWC s8 (pixel_stride >=
// Cout). supports(): what conv2d_s8_sse41 accepts, with Cout <= 4. Packed constants (pack hook):
// weights [kh][nv][Cout][2L] int16, lane bias and requant, zp_in (Cout4Layout); workspace: the
// packed size (the no-pack case) plus the row cache. Requantization matches lib/kernels/requant.h.
#define DEEPTAM_MADD_NS sse41
#include "ports/x86/conv_s8_cout4_x86.h"

namespace deeptam {
namespace ports {
namespace sse41 {

bool conv2d_s8_cout4_sse41_supports(const KernelCall& call) {
  ConvGeometry g;
  return c4_geometry_ok(call, &g);
}

size_t conv2d_s8_cout4_sse41_workspace(const KernelCall& call) { return c4_workspace<Sse41>(call); }

size_t conv2d_s8_cout4_sse41_pack_bytes(const KernelCall& call) {
  return c4_pack_bytes<Sse41>(call);
}

Status conv2d_s8_cout4_sse41_pack(const KernelCall& call, void* packed) {
  return c4_pack_entry<Sse41>(call, packed);
}

Status conv2d_s8_cout4_sse41(const KernelCall& call) { return c4_run<Sse41>(call); }

}  // namespace sse41
}  // namespace ports
}  // namespace deeptam
