// Axis-angle rotations for the renderer through host/synthetic/portable_math.h, in place of
// Eigen::AngleAxisd, whose std::sin / std::cos / std::atan2 round differently across targets.
#ifndef DEEPTAM_HOST_SYNTHETIC_ROTATION_H_
#define DEEPTAM_HOST_SYNTHETIC_ROTATION_H_

#include <cmath>

#include <Eigen/Geometry>

#include "host/synthetic/portable_math.h"

namespace deeptam {
namespace synthetic {

/// Rotation by `angle` radians about the unit vector `axis` (Rodrigues).
inline Eigen::Matrix3d rotation_about(double angle, const Eigen::Vector3d& axis) {
  double s, c;
  portable::sincos(angle, &s, &c);
  Eigen::Matrix3d k;
  k << 0, -axis.z(), axis.y(), axis.z(), 0, -axis.x(), -axis.y(), axis.x(), 0;
  return Eigen::Matrix3d::Identity() + s * k + (1 - c) * (k * k);
}

/// Angle in [0, pi] and unit axis of a rotation matrix, through its quaternion (robust at every
/// angle; the axis is x for the identity).
inline void angle_axis_of(const Eigen::Matrix3d& r, double* angle, Eigen::Vector3d* axis) {
  const Eigen::Quaterniond q(r);
  const double n = q.vec().norm();
  *angle = 2 * portable::atan2(n, std::fabs(q.w()));
  *axis =
      n > 0 ? Eigen::Vector3d((q.w() < 0 ? -1.0 : 1.0) * q.vec() / n) : Eigen::Vector3d::UnitX();
}

}  // namespace synthetic
}  // namespace deeptam

#endif  // DEEPTAM_HOST_SYNTHETIC_ROTATION_H_
