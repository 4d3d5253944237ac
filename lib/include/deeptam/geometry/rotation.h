// Rotation conversions (docs/design.md §4.5) and the in-graph pose-increment composition
// (§4.6). The float32 functions follow the evaluation order of the reference CPU kernels
// (shared/deeptam/fixtures/README.md, items 6 and 7) and reproduce the rot_* fixtures bit for
// bit with glibc's sinf/cosf/acosf when compiled without FMA contraction.
#ifndef DEEPTAM_GEOMETRY_ROTATION_H_
#define DEEPTAM_GEOMETRY_ROTATION_H_

#include <Eigen/Core>

namespace deeptam {
namespace geometry {

/// Angle-axis r = θ·u (rad) to a rotation matrix by Rodrigues; identity when θ <= 1e-6.
/// Matches lmbspecialops convert_to_rotation_matrix (float32). Pure; thread safe.
Eigen::Matrix3f angle_axis_to_rotation_matrix(const Eigen::Vector3f& aa);

/// Rotation matrix to angle-axis: θ = acos(clamp((trace − 1)/2, −1, 1)), zero for θ < 1e-6,
/// else θ/(2 sin θ)·(R21 − R12, R02 − R20, R10 − R01). Unstable near θ = π (as the reference).
Eigen::Vector3f rotation_matrix_to_angle_axis(const Eigen::Matrix3f& R);

/// Double-precision twins (driver side, §4.5 last item): same formulas in float64.
Eigen::Matrix3d angle_axis_to_rotation_matrix(const Eigen::Vector3d& aa);
Eigen::Vector3d rotation_matrix_to_angle_axis(const Eigen::Matrix3d& R);

/// R = A·B in float32 with the reference's row order (A[i][0]·B0j + (A[i][1]·B1j + A[i][2]·B2j)).
Eigen::Matrix3f mat3_mul(const Eigen::Matrix3f& A, const Eigen::Matrix3f& B);
/// y = R·x + t in float32, per row (R[i][0]·x0 + (R[i][1]·x1 + R[i][2]·x2)) + t[i].
Eigen::Vector3f rigid_apply(const Eigen::Matrix3f& R, const Eigen::Vector3f& t,
                            const Eigen::Vector3f& x);

/// Relative pose keyframe → camera as angle-axis + translation (what the networks take).
struct RelativePose {
  Eigen::Vector3f r = Eigen::Vector3f::Zero();  ///< angle-axis, rad
  Eigen::Vector3f t = Eigen::Vector3f::Zero();  ///< metres
};

/// §4.6 apply_motion_increment: R_next = Rot(δr)·Rot(r_prev), t_next = δt + Rot(δr)·t_prev,
/// r_next = AngleAxis(R_next); i.e. T_next = δT ∘ T_prev (increment in the guess camera frame).
/// float32 like the graph (tf.matmul's summation order is not specified; ours is mat3_mul's).
RelativePose compose_increment(const RelativePose& prev, const RelativePose& increment);

}  // namespace geometry
}  // namespace deeptam

#endif  // DEEPTAM_GEOMETRY_ROTATION_H_
