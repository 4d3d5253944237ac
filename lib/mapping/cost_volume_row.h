// Internal: how the mapper fills the per-frame fields of a cost-volume row's arguments
// (lib/kernels/params/cost_volume_row.h), shared with tests/kernels/cost_volume_row_test.cc.
#ifndef DEEPTAM_LIB_MAPPING_COST_VOLUME_ROW_H_
#define DEEPTAM_LIB_MAPPING_COST_VOLUME_ROW_H_

#include <Eigen/Core>

#include "deeptam/geometry/camera.h"
#include "lib/kernels/params/cost_volume_row.h"

namespace deeptam {
namespace mapping {

/// The per-frame fields of a row's arguments: the camera at the cost volume's size, the
/// keyframe → frame pose, and the sizes (the mapper and the kernel tests fill them alike).
inline void set_row_frame(const geometry::PinholeCamera& cam, const Eigen::Matrix3f& R,
                          const Eigen::Vector3f& t, int32_t width, int32_t height, int32_t labels,
                          CostVolumeRowArgs* g) {
  g->fx = cam.fx;
  g->fy = cam.fy;
  g->cx = cam.cx;
  g->cy = cam.cy;
  g->inv_fx = cam.inv_fx;
  g->inv_fy = cam.inv_fy;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) g->r[3 * r + c] = R(r, c);
    g->t[r] = t[r];
  }
  g->width = width;
  g->height = height;
  g->labels = labels;
}

}  // namespace mapping
}  // namespace deeptam

#endif  // DEEPTAM_LIB_MAPPING_COST_VOLUME_ROW_H_
