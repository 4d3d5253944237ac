// Shared projection of TransferKeyFrame2 and DepthToFlow (docs/design.md §4, fixtures README
// items 1-4). Internal header: static inline, float32, reference evaluation order.
#ifndef DEEPTAM_LIB_GEOMETRY_PROJECTION_H_
#define DEEPTAM_LIB_GEOMETRY_PROJECTION_H_

#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "deeptam/geometry/camera.h"

namespace deeptam {
namespace geometry {
namespace detail {

struct Projected {
  float u, v, z;  // continuous target coordinates (0.5-centred) and target camera z
};

/// std::isfinite as a compare (false for NaN and ±inf), so that loops using it stay branch-free.
static inline bool finite(float v) { return std::fabs(v) <= std::numeric_limits<float>::max(); }

/// Metric depth of a stored depth value; false when the pixel is invalid (d <= 0 or non-finite).
/// `&`, not `&&`: no branch (transfer_keyframe_project's loop vectorizes).
static inline bool metric_depth(float stored, bool inverse_depth, float* d) {
  *d = inverse_depth ? 1.0f / stored : stored;
  return (*d > 0.0f) & finite(*d);
}

static inline Projected project_pixel(const PinholeCamera& cam, int x, int y, float d,
                                      const Eigen::Matrix3f& R, const Eigen::Vector3f& t) {
  const float nx = (static_cast<float>(x) + 0.5f - cam.cx) * cam.inv_fx;
  const float ny = (static_cast<float>(y) + 0.5f - cam.cy) * cam.inv_fy;
  const float X0 = d * nx, X1 = d * ny, X2 = d;
  const float Y0 = (R(0, 0) * X0 + (R(0, 1) * X1 + R(0, 2) * X2)) + t[0];
  const float Y1 = (R(1, 0) * X0 + (R(1, 1) * X1 + R(1, 2) * X2)) + t[1];
  const float Y2 = (R(2, 0) * X0 + (R(2, 1) * X1 + R(2, 2) * X2)) + t[2];
  return {cam.fx * (Y0 / Y2) + cam.cx, cam.fy * (Y1 / Y2) + cam.cy, Y2};
}

}  // namespace detail
}  // namespace geometry
}  // namespace deeptam

#endif  // DEEPTAM_LIB_GEOMETRY_PROJECTION_H_
