// SE(3) in the world-to-camera convention (docs/design.md §2.4), float64.
#include "deeptam/geometry/se3.h"

#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/SVD>

namespace deeptam {
namespace geometry {

Se3 Se3::from_angle_axis(const Eigen::Vector3d& aa, const Eigen::Vector3d& t) {
  Se3 p;
  p.R = angle_axis_to_rotation_matrix(aa);
  p.t = t;
  return p;
}

Se3 Se3::from_tum_camera_to_world(const Eigen::Vector3d& t, const Eigen::Vector4d& q_xyzw) {
  Eigen::Quaterniond q(q_xyzw[3], q_xyzw[0], q_xyzw[1], q_xyzw[2]);
  q.normalize();
  Se3 c2w;
  c2w.R = q.toRotationMatrix();
  c2w.t = t;
  return c2w.inverse();
}

void Se3::to_tum_camera_to_world(Eigen::Vector3d* t_out, Eigen::Vector4d* q_xyzw) const {
  const Se3 c2w = inverse();
  Eigen::Quaterniond q(c2w.R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  *t_out = c2w.t;
  *q_xyzw = Eigen::Vector4d(q.x(), q.y(), q.z(), q.w());
}

Se3 Se3::operator*(const Se3& other) const {
  Se3 p;
  p.R = R * other.R;
  p.t = R * other.t + t;
  return p;
}

Se3 Se3::inverse() const {
  Se3 p;
  p.R = R.transpose();
  p.t = -(p.R * t);
  return p;
}

Eigen::Vector3d Se3::angle_axis() const { return rotation_matrix_to_angle_axis(R); }

Se3 relative_pose(const Se3& world_to_key, const Se3& world_to_current) {
  Se3 p;
  p.R = world_to_current.R * world_to_key.R.transpose();
  p.t = world_to_current.t - p.R * world_to_key.t;
  return p;
}

Se3 absolute_from_relative(const Se3& world_to_key, const Se3& key_to_current) {
  Se3 p;
  p.R = key_to_current.R * world_to_key.R;
  p.t = key_to_current.t + key_to_current.R * world_to_key.t;
  return p;
}

RelativePose to_relative_pose(const Se3& key_to_current) {
  RelativePose p;
  p.r = key_to_current.angle_axis().cast<float>();
  p.t = key_to_current.t.cast<float>();
  return p;
}

Se3 from_relative_pose(const RelativePose& p) {
  return Se3::from_angle_axis(p.r.cast<double>(), p.t.cast<double>());
}

const char* pose_error_message(PoseError e) {
  switch (e) {
    case PoseError::kNone:
      return "valid";
    case PoseError::kNonFinite:
      return "a rotation or translation entry is NaN or Inf";
    case PoseError::kNotOrthonormal:
      return "the rotation is not orthonormal (|R^T R - I| > 1e-3)";
    case PoseError::kReflection:
      return "the rotation has det <= 0 (a reflection)";
  }
  return "?";
}

PoseError sanitize_rotation(Eigen::Matrix3d* R, double tolerance) {
  if (!R->allFinite()) return PoseError::kNonFinite;
  const double dev = (R->transpose() * *R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(dev <= tolerance)) return PoseError::kNotOrthonormal;
  if (!(R->determinant() > 0)) return PoseError::kReflection;
  if (dev > 1e-12) {
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(*R, Eigen::ComputeFullU | Eigen::ComputeFullV);
    *R = svd.matrixU() * svd.matrixV().transpose();  // det > 0 was checked: no sign fix needed
  }
  return PoseError::kNone;
}

PoseError sanitize_pose(Se3* pose, double tolerance) {
  if (!pose->t.allFinite()) return PoseError::kNonFinite;
  return sanitize_rotation(&pose->R, tolerance);
}

}  // namespace geometry
}  // namespace deeptam
