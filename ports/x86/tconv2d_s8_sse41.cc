// tconv2d_s8_sse41: transposed 2-D convolution (scatter form of deeptam/ops.h; sh*sw phase classes,
// each a stride-1 correlation with a ceil(kh/sh) x ceil(kw/sw) sub-kernel, as in
// tconv2d_s8_avx512vnni), int8 in/out, SSE4.1. Same contract as tconv2d_s8_reference. Layouts: x
// NHWC s8 or u8 (pixel_stride >= Cin), per-tensor or per-channel zero points; weights OHWI s8 (per
// output channel), bias s32 [Cout], requant s32 [Cout, 4]; y NHWC s8 (pixel_stride >= Cout).
// Arithmetic: x - zp_in and w widened to int16, (v)pmaddwd into exact int32 lanes (never a
// saturating int16 sum, docs/style.md 2.5); 4 int32 lanes (xmm), tile up to 4 px x 12 oc (6 x 8, 8
// x 4 for narrower groups); see conv_s8_core_madd_x86.h. Packed constants (pack hook, once at
// Engine::init; packed into the workspace by run() when call.packed is null): weights
// [Cout/L][taps][Cin/2][L][2] int16, bias, requant, zp_in. supports(): everything
// tconv2d_s8_reference accepts with ceil(kh/sh) <= 16, kh*kw <= 4096, weights < 2^29 elements.
// pack_bytes: P = align64(sh*sw*nocb*JH*JW*k2*4L) + align64(sh*sw*nocb*4L) +
// nocb*sizeof(MaddRequant<L>) + align64(2*cin2). Workspace: P + (JH + 1) * align64(Wp * 2 * cin2) +
// 64, JH = ceil(kh/sh), Wp = JW
// - 1 + max(in_w, (out_w - 1 + pl)/sw + 1). P is always included (the no-pack case; the ABI gives
// workspace() no way to
//   know that the engine packs).
// Requantization matches lib/kernels/requant.h (bit-exact, see conv_s8_core_madd_x86.h).
#define DEEPTAM_MADD_NS sse41
#include "ports/x86/conv_s8_core_madd_x86.h"

namespace deeptam {
namespace ports {
namespace sse41 {

bool tconv2d_s8_sse41_supports(const KernelCall& call) {
  ConvGeometry g;
  return madd_geometry_ok(call, /*transposed=*/true, &g);
}

size_t tconv2d_s8_sse41_workspace(const KernelCall& call) {
  return madd_workspace<Sse41>(call, /*transposed=*/true);
}

size_t tconv2d_s8_sse41_pack_bytes(const KernelCall& call) {
  return madd_pack_bytes<Sse41>(call, /*transposed=*/true);
}

Status tconv2d_s8_sse41_pack(const KernelCall& call, void* packed) {
  return madd_pack<Sse41>(call, /*transposed=*/true, packed);
}

Status tconv2d_s8_sse41(const KernelCall& call) {
  return madd_run<Sse41>(call, /*transposed=*/true);
}

}  // namespace sse41
}  // namespace ports
}  // namespace deeptam
