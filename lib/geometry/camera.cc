// Pinhole camera with normalized intrinsics, float32 in the reference ops' order.
#include "deeptam/geometry/camera.h"

namespace deeptam {
namespace geometry {

PinholeCamera PinholeCamera::from_normalized(const NormalizedIntrinsics& k, int32_t width,
                                             int32_t height) {
  PinholeCamera c;
  const auto w = static_cast<float>(width), h = static_cast<float>(height);
  c.fx = k.fx * w;
  c.fy = k.fy * h;
  c.cx = k.cx * w;
  c.cy = k.cy * h;
  c.inv_fx = 1.0f / c.fx;
  c.inv_fy = 1.0f / c.fy;
  c.width = width;
  c.height = height;
  return c;
}

Eigen::Vector2f PinholeCamera::pixel_ray(int32_t x, int32_t y) const {
  return {(static_cast<float>(x) + 0.5f - cx) * inv_fx,
          (static_cast<float>(y) + 0.5f - cy) * inv_fy};
}

Eigen::Vector2f PinholeCamera::project(const Eigen::Vector3f& p) const {
  return {fx * (p[0] / p[2]) + cx, fy * (p[1] / p[2]) + cy};
}

Eigen::Vector3f PinholeCamera::unproject(int32_t x, int32_t y, float z) const {
  const Eigen::Vector2f n = pixel_ray(x, y);
  return {z * n[0], z * n[1], z};
}

}  // namespace geometry
}  // namespace deeptam
