// cost_volume_row_avx2: the mapper's cost-volume sampling row
// (lib/kernels/params/cost_volume_row.h), AVX2, 8 pixels of one label per step (x outer, labels
// inner, so the key row and the pixel terms of the warp are computed once per 8 pixels), then
// the row's box / confidence / aggregation (cost_volume_accumulate_row, compiled here with AVX2).
// Layouts: key row and frame u8 RGB interleaved; a label-major uint32 [labels][w]; mask u8 [w].
// supports(): every row the reference takes. Workspace: none (stack only). Float32: the
// reference's warp expression in every lane (mul, add, one divps; -ffp-contract=off,
// ports/CMakeLists.txt), so sample positions are bit-identical; the taps are plain 64-bit loads
// (no gathers): on the inside path straight from the frame, on the border path from a clamped
// offset, shifted back and masked. Integer sampling uses wx·a + (2^15 − wx)·b = wx·(a − b) +
// 2^15·b (exact). Matches cost_volume_row_reference bit for bit.
#define DEEPTAM_CV_NS avx2
#include "ports/x86/cost_volume_row_core_avx2.h"

namespace deeptam {
namespace ports {
namespace avx2 {

Status cost_volume_row_avx2(const KernelCall& call) {
  const CostVolumeRowArgs& g = cost_volume_row_args(call);
  if (g.a != nullptr) sample_row(g);
  if (g.num != nullptr) cost_volume_accumulate_row(g);
  return Status::kOk;
}

}  // namespace avx2
}  // namespace ports
}  // namespace deeptam
