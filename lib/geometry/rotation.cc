// Rotation conversions and increment composition; evaluation order of the reference CPU kernels
// (fixtures README items 6, 7). Built with -ffp-contract=off (lib/CMakeLists.txt).
#include "deeptam/geometry/rotation.h"

#include <algorithm>
#include <cmath>

namespace deeptam {
namespace geometry {
namespace {

template <typename T>
Eigen::Matrix<T, 3, 3> aa_to_matrix(const Eigen::Matrix<T, 3, 1>& r, T eps) {
  const T theta = std::sqrt(r[0] * r[0] + (r[1] * r[1] + r[2] * r[2]));
  Eigen::Matrix<T, 3, 3> R = Eigen::Matrix<T, 3, 3>::Identity();
  if (!(theta > eps)) return R;  // identity for θ <= 1e-6 (and NaN)
  const T u0 = r[0] / theta, u1 = r[1] / theta, u2 = r[2] / theta;
  const T s = std::sin(theta), c = std::cos(theta);
  const T w0 = (T(1) - c) * u0, w1 = (T(1) - c) * u1, w2 = (T(1) - c) * u2;
  R(0, 0) = w0 * u0 + c;
  R(1, 1) = w1 * u1 + c;
  R(2, 2) = w2 * u2 + c;
  R(0, 1) = w0 * u1 - s * u2;
  R(1, 0) = w0 * u1 + s * u2;
  R(0, 2) = w0 * u2 + s * u1;
  R(2, 0) = w0 * u2 - s * u1;
  R(1, 2) = w1 * u2 - s * u0;
  R(2, 1) = w1 * u2 + s * u0;
  return R;
}

template <typename T>
Eigen::Matrix<T, 3, 1> matrix_to_aa(const Eigen::Matrix<T, 3, 3>& R, T eps) {
  const T tr = R(0, 0) + (R(1, 1) + R(2, 2));
  const T cos_theta = std::min(T(1), std::max(T(-1), (tr - T(1)) * T(0.5)));
  const T theta = std::acos(cos_theta);
  Eigen::Matrix<T, 3, 1> aa = Eigen::Matrix<T, 3, 1>::Zero();
  if (theta < eps) return aa;
  const T k = T(1) / (T(2) * std::sin(theta));
  aa[0] = ((R(2, 1) - R(1, 2)) * k) * theta;
  aa[1] = ((R(0, 2) - R(2, 0)) * k) * theta;
  aa[2] = ((R(1, 0) - R(0, 1)) * k) * theta;
  return aa;
}

}  // namespace

Eigen::Matrix3f angle_axis_to_rotation_matrix(const Eigen::Vector3f& aa) {
  return aa_to_matrix<float>(aa, 1e-6f);
}
Eigen::Vector3f rotation_matrix_to_angle_axis(const Eigen::Matrix3f& R) {
  return matrix_to_aa<float>(R, 1e-6f);
}
Eigen::Matrix3d angle_axis_to_rotation_matrix(const Eigen::Vector3d& aa) {
  return aa_to_matrix<double>(aa, 1e-6);
}
Eigen::Vector3d rotation_matrix_to_angle_axis(const Eigen::Matrix3d& R) {
  return matrix_to_aa<double>(R, 1e-6);
}

Eigen::Matrix3f mat3_mul(const Eigen::Matrix3f& A, const Eigen::Matrix3f& B) {
  Eigen::Matrix3f C;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      C(i, j) = A(i, 0) * B(0, j) + (A(i, 1) * B(1, j) + A(i, 2) * B(2, j));
    }
  }
  return C;
}

Eigen::Vector3f rigid_apply(const Eigen::Matrix3f& R, const Eigen::Vector3f& t,
                            const Eigen::Vector3f& x) {
  Eigen::Vector3f y;
  for (int i = 0; i < 3; ++i) y[i] = (R(i, 0) * x[0] + (R(i, 1) * x[1] + R(i, 2) * x[2])) + t[i];
  return y;
}

RelativePose compose_increment(const RelativePose& prev, const RelativePose& increment) {
  const Eigen::Matrix3f dR = angle_axis_to_rotation_matrix(increment.r);
  const Eigen::Matrix3f R_prev = angle_axis_to_rotation_matrix(prev.r);
  RelativePose next;
  next.r = rotation_matrix_to_angle_axis(mat3_mul(dR, R_prev));
  next.t = rigid_apply(dR, increment.t, prev.t);
  return next;
}

}  // namespace geometry
}  // namespace deeptam
