// Depth metrics of ARCHITECTURE.md §10.2 (sc-inv, L1-rel, L1-inv, L1, RMSE, RMSE(log), sq-rel,
// log10, inlier ratios δ < 1.25^k) of a depth map against the ground truth, and their mean over
// keyframes: what `deeptam eval depth`, the quantization pipeline's end-task figures and the
// tests report. docs/mapping.md gives the formulas.
#ifndef DEEPTAM_HOST_EVAL_DEPTH_EVAL_H_
#define DEEPTAM_HOST_EVAL_DEPTH_EVAL_H_

#include <cstddef>
#include <cstdint>

namespace deeptam {
namespace eval {

/// Over the pixels where both depths are finite and > 0 (metric depth in metres). count = 0
/// when no pixel is valid (all other fields 0 then).
struct DepthMetrics {
  int64_t count = 0;
  double sc_inv = 0;    ///< sqrt(mean E² − mean(E)²), E = ln D − ln D_gt
  double l1_rel = 0;    ///< mean |D − D_gt| / D_gt
  double l1_inv = 0;    ///< mean |1/D − 1/D_gt| (m⁻¹)
  double l1 = 0;        ///< mean |D − D_gt| (m)
  double rmse = 0;      ///< sqrt(mean (D − D_gt)²)
  double rmse_log = 0;  ///< sqrt(mean E²)
  double sq_rel = 0;    ///< mean (D − D_gt)² / D_gt
  double log10 = 0;     ///< mean |log10 D − log10 D_gt|
  double delta1 = 0, delta2 = 0, delta3 = 0;  ///< fraction with max(D/D_gt, D_gt/D) < 1.25^k
};

/// Accumulates in float64 in pixel order. No allocation.
DepthMetrics compute_depth_metrics(const float* depth, const float* depth_gt, size_t n);

/// The same for two inverse-depth maps (what the mapper outputs): each finite value > 0 is
/// inverted in float32, the others are invalid pixels.
DepthMetrics compute_inverse_depth_metrics(const float* inverse_depth,
                                           const float* inverse_depth_gt, size_t n);

/// The mean of every metric over the maps with count > 0 (count: their pixels in total);
/// *used = how many maps that is. All zero when none.
DepthMetrics mean_depth_metrics(const DepthMetrics* maps, size_t n, int* used);

}  // namespace eval
}  // namespace deeptam

#endif  // DEEPTAM_HOST_EVAL_DEPTH_EVAL_H_
