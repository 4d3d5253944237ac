// Rigid motions in the project's pose convention (docs/design.md §2.4): a stored pose is
// world-to-camera, X_cam = R·X_world + t, float64. Convert at the edges (dataset readers,
// trajectory writers), nowhere else.
#ifndef DEEPTAM_GEOMETRY_SE3_H_
#define DEEPTAM_GEOMETRY_SE3_H_

#include <cstdint>

#include <Eigen/Core>

#include "deeptam/geometry/rotation.h"

namespace deeptam {
namespace geometry {

/// A rigid motion X' = R·X + t (float64). Value type, no allocation.
struct Se3 {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  static Se3 identity() { return Se3{}; }
  /// From angle-axis (rad) and translation (m).
  static Se3 from_angle_axis(const Eigen::Vector3d& aa, const Eigen::Vector3d& t);
  /// From a TUM trajectory line (camera-to-world t, q = (qx, qy, qz, qw)): returns the
  /// world-to-camera pose (the quaternion is normalized first).
  static Se3 from_tum_camera_to_world(const Eigen::Vector3d& t, const Eigen::Vector4d& q_xyzw);
  /// The camera-to-world (t, q = (qx, qy, qz, qw), qw >= 0) of this world-to-camera pose.
  void to_tum_camera_to_world(Eigen::Vector3d* t, Eigen::Vector4d* q_xyzw) const;

  /// (this ∘ other)(X) = this(other(X)).
  Se3 operator*(const Se3& other) const;
  Se3 inverse() const;
  Eigen::Vector3d apply(const Eigen::Vector3d& x) const { return R * x + t; }
  Eigen::Vector3d angle_axis() const;
  /// Camera centre in world coordinates of a world-to-camera pose: c = −Rᵀt.
  Eigen::Vector3d camera_centre() const { return -R.transpose() * t; }
};

/// T_KC = T_C ∘ T_K⁻¹: maps keyframe-camera to current-camera coordinates (R_KC = R_C·R_Kᵀ,
/// t_KC = t_C − R_KC·t_K).
Se3 relative_pose(const Se3& world_to_key, const Se3& world_to_current);
/// T_C = T_KC ∘ T_K (R_C = R_KC·R_K, t_C = t_KC + R_KC·t_K).
Se3 absolute_from_relative(const Se3& world_to_key, const Se3& key_to_current);

/// Float32 network form (angle-axis + translation) of a relative pose, and back.
RelativePose to_relative_pose(const Se3& key_to_current);
Se3 from_relative_pose(const RelativePose& p);

/// Largest |(RᵀR − I)_ij| accepted in a rotation from outside (pose files, callers). Within it
/// sanitize_rotation() replaces R by the nearest rotation (7-Scenes matrices are off by up to
/// 2.7e-4); beyond it the pose is rejected.
constexpr double kRotationTolerance = 1e-3;

enum class PoseError : uint8_t {
  kNone = 0,
  kNonFinite,       ///< a NaN or Inf in R or t
  kNotOrthonormal,  ///< max |RᵀR − I| > tolerance
  kReflection,      ///< det R <= 0
};
/// A short lower-case description ("a rotation or translation entry is NaN or Inf", ...).
const char* pose_error_message(PoseError e);

/// Checks *R (finite, orthonormal within `tolerance`, det > 0) and, when it deviates from
/// orthonormality by more than 1e-12, replaces it by the nearest rotation (SVD). *R is left
/// untouched on error. Pure, no allocation.
PoseError sanitize_rotation(Eigen::Matrix3d* R, double tolerance = kRotationTolerance);
/// As sanitize_rotation() for pose->R, and pose->t must be finite.
PoseError sanitize_pose(Se3* pose, double tolerance = kRotationTolerance);

}  // namespace geometry
}  // namespace deeptam

#endif  // DEEPTAM_GEOMETRY_SE3_H_
