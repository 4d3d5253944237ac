// The sampling row of the mapper's fixed-point cost volume (lib/mapping/cost_volume.cc,
// docs/mapping.md "Fixed point"): the hot loop of cost_volume_s8 as a stage kernel of the
// KernelTable (StageKernel::kCostVolumeRow). Types only.
//
// For one image row y and every label l and pixel x of it (cost-volume size w x h):
//   d      = depth[l] (fixed band, depth_ok[l]) or 1/(base_row[x]·lambda[l]) (narrow band,
//            valid when d > 0 and finite), the float32 ops of geometry::detail::metric_depth;
//   (u, v) = project_pixel(x, y, d, R, t) (lib/geometry/projection.h, same float32 ops and
//            evaluation order, no FMA contraction), flow = (u, v) − (x + 0.5, y + 0.5),
//            sample position (sx, sy) = (x, y) + flow, in the image when −1 < sx < w, −1 < sy < h;
//   M      = the reference's warped interior mask (radius 2) as the same float32 sum, ≠ 0;
//   Ĩ_c    = Q15 bilinear weights round(dx·2^15), horizontal pass rounded to Q7, vertical pass
//            rounded to Q10, of v = 2·u8 − 255 (out-of-image taps are 0);
//   a[l·w + x] = 5·|K_R − Ĩ_R| + 16·|K_G − Ĩ_G| + 11·|K_B − Ĩ_B| (K in Q10 of v), uint32;
//   mask[x]    = interior(x, y) ∧ all labels valid (0 / 1).
// Every kernel reproduces lib/kernels/cost_volume_row_reference.cc bit for bit; it reads only
// the frame, the key row and base_row, and writes only a and mask (no scratch).
#ifndef DEEPTAM_LIB_KERNELS_PARAMS_COST_VOLUME_ROW_H_
#define DEEPTAM_LIB_KERNELS_PARAMS_COST_VOLUME_ROW_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/kernel_abi.h"

namespace deeptam {

/// One row of one frame. All pointers are non-null except base_row (null: fixed band).
struct CostVolumeRowArgs {
  float fx = 0, fy = 0, cx = 0, cy = 0, inv_fx = 0, inv_fy = 0;  ///< PinholeCamera at w x h
  float r[9] = {};  ///< keyframe → frame rotation, row-major (R(i, j) = r[3i + j])
  float t[3] = {};
  int32_t width = 0, height = 0, labels = 0;  ///< w, h >= 1; labels 2..64
  int32_t y = 0;                              ///< row, 0..h-1
  const float* lambda = nullptr;              ///< labels scales λ_l
  const float* depth = nullptr;               ///< fixed band: metric depth 1/λ_l per label
  const uint8_t* depth_ok = nullptr;  ///< fixed band: metric_depth's verdict per label (0 / 1)
  const float* base_row = nullptr;    ///< narrow band: row y of B (w floats); null: fixed band
  const uint8_t* key_row = nullptr;   ///< keyframe row y, u8 RGB interleaved (3w bytes)
  const uint8_t* frame = nullptr;     ///< frame image, u8 RGB interleaved (3·w·h bytes)
  uint32_t* a = nullptr;              ///< out: labels x w weighted differences, label-major
  uint8_t* mask = nullptr;            ///< out: w validity bytes
};

/// The row's arguments as a stage kernel receives them: KernelCall::args points to one
/// CostVolumeRowArgs (the other fields of the call are unused). Entries are named
/// `cost_volume_row_<isa>`, need no workspace and accept every row (supports() is true).
static inline const CostVolumeRowArgs& cost_volume_row_args(const KernelCall& call) {
  return *static_cast<const CostVolumeRowArgs*>(call.args);
}
static inline bool cost_volume_row_supports(const KernelCall& call) { return call.args != nullptr; }
static inline size_t cost_volume_row_workspace(const KernelCall& /*call*/) { return 0; }

}  // namespace deeptam

#endif  // DEEPTAM_LIB_KERNELS_PARAMS_COST_VOLUME_ROW_H_
