// Internal: how the mapper fills the per-frame fields of a cost-volume row's arguments
// (lib/kernels/params/cost_volume_row.h), shared with tests/kernels/cost_volume_row_test.cc.
#ifndef DEEPTAM_LIB_MAPPING_COST_VOLUME_ROW_H_
#define DEEPTAM_LIB_MAPPING_COST_VOLUME_ROW_H_

#include <Eigen/Core>

#include "deeptam/geometry/camera.h"
#include "lib/kernels/params/cost_volume_row.h"

namespace deeptam {
namespace mapping {

/// The per-frame fields of a row's arguments: the keyframe → frame warp of the plane at inverse
/// depth q as affine forms in (1, x, y, q) (lib/kernels/params/cost_volume_row.h), and the sizes
/// (the mapper and the kernel tests fill them alike). With the ray n = ((x + 0.5 − cx)/fx,
/// (y + 0.5 − cy)/fy, 1) and Y = R·n + q·t (the camera point times q): U = fx·Y0 + (cx − 0.5)·Y2,
/// V = fy·Y1 + (cy − 0.5)·Y2, D = Y2, so U/D, V/D is the frame pixel (0-centred) the reference's
/// DepthToFlow + warp samples. Coefficients in float64, rounded once to float32.
inline void set_row_frame(const geometry::PinholeCamera& cam, const Eigen::Matrix3f& R,
                          const Eigen::Vector3f& t, int32_t width, int32_t height, int32_t labels,
                          CostVolumeRowArgs* g) {
  const double fx = cam.fx, fy = cam.fy, cx = cam.cx, cy = cam.cy;
  double y_k[3][4];  // Y_k's coefficients of (1, x, y, q)
  for (int k = 0; k < 3; ++k) {
    const double r0 = R(k, 0), r1 = R(k, 1), r2 = R(k, 2);
    y_k[k][0] = r0 * (0.5 - cx) / fx + r1 * (0.5 - cy) / fy + r2;
    y_k[k][1] = r0 / fx;
    y_k[k][2] = r1 / fy;
    y_k[k][3] = t[k];
  }
  for (int j = 0; j < 4; ++j) {
    g->eu[j] = static_cast<float>(fx * y_k[0][j] + (cx - 0.5) * y_k[2][j]);
    g->ev[j] = static_cast<float>(fy * y_k[1][j] + (cy - 0.5) * y_k[2][j]);
    g->ed[j] = static_cast<float>(y_k[2][j]);
  }
  g->width = width;
  g->height = height;
  g->labels = labels;
}

}  // namespace mapping
}  // namespace deeptam

#endif  // DEEPTAM_LIB_MAPPING_COST_VOLUME_ROW_H_
