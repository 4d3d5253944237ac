// conv2d_s8_sse41: 2-D convolution, int8 in/out, SSE4.1. Same contract as conv2d_s8_reference.
// Layouts: x NHWC s8 or u8 (pixel_stride >= Cin), per-tensor or per-channel zero points; weights
// OHWI s8 (per output channel), bias s32 [Cout], requant s32 [Cout, 4]; y NHWC s8
// (pixel_stride >= Cout).
// Arithmetic: x - zp_in and w widened to int16, (v)pmaddwd into exact int32 lanes (never a
// saturating int16 sum, docs/style.md 2.5); 4 int32 lanes (xmm), tile up to 4 px x 12 oc (6 x 8, 8
// x 4 for narrower groups); see conv_s8_core_madd_x86.h. Packed constants (pack hook, once at
// Engine::init; packed into the workspace by run() when call.packed is null): weights
// [Cout/L][taps][Cin/2][L][2] int16, bias, requant, zp_in. supports(): everything
// conv2d_s8_reference accepts with kh <= 16, weights < 2^29 elements. pack_bytes: P =
// align64(nocb*kh*kw*k2*4L) + align64(nocb*4L) + nocb*sizeof(MaddRequant<L>) + align64(2*cin2).
// Workspace: P + (kh + 1) * align64(Wp * 2 * cin2) + 64, Wp = in_w + pad_left + pad_right, cin2 =
// 2*ceil(Cin/2). P is always included (the no-pack case; the ABI gives workspace() no way to
//   know that the engine packs).
// Requantization matches lib/kernels/requant.h (bit-exact, see conv_s8_core_madd_x86.h).
#define DEEPTAM_MADD_NS sse41
#include "ports/x86/conv_s8_core_madd_x86.h"

namespace deeptam {
namespace ports {
namespace sse41 {

bool conv2d_s8_sse41_supports(const KernelCall& call) {
  ConvGeometry g;
  return madd_geometry_ok(call, /*transposed=*/false, &g);
}

size_t conv2d_s8_sse41_workspace(const KernelCall& call) {
  return madd_workspace<Sse41>(call, /*transposed=*/false);
}

size_t conv2d_s8_sse41_pack_bytes(const KernelCall& call) {
  return madd_pack_bytes<Sse41>(call, /*transposed=*/false);
}

Status conv2d_s8_sse41_pack(const KernelCall& call, void* packed) {
  return madd_pack<Sse41>(call, /*transposed=*/false, packed);
}

Status conv2d_s8_sse41(const KernelCall& call) {
  return madd_run<Sse41>(call, /*transposed=*/false);
}

}  // namespace sse41
}  // namespace ports
}  // namespace deeptam
