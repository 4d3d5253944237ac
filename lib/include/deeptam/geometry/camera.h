// Pinhole camera with normalized intrinsics (docs/design.md §2.3): k = [fx/W, fy/H, cx/W, cy/H];
// pixel (x, y) has its centre at continuous (x + 0.5, y + 0.5), so cx = 0.5 is the image centre.
// The same 4-vector serves every resolution.
#ifndef DEEPTAM_GEOMETRY_CAMERA_H_
#define DEEPTAM_GEOMETRY_CAMERA_H_

#include <cstdint>

#include <Eigen/Core>

namespace deeptam {
namespace geometry {

/// Normalized intrinsics [fx/W, fy/H, cx/W, cy/H] (0.5-centred pixels).
struct NormalizedIntrinsics {
  float fx = 0, fy = 0, cx = 0, cy = 0;
};

/// The networks' camera ("SUN3D intrinsics" of the reference): 285.1711 px at 320x240.
constexpr NormalizedIntrinsics kCanonicalIntrinsics{0.89115971f, 1.18821287f, 0.5f, 0.5f};
constexpr int32_t kCanonicalWidth = 320;
constexpr int32_t kCanonicalHeight = 240;

/// Pixel intrinsics of a WxH tensor, evaluated as the reference ops do (float32):
/// f = (k0·W, k1·H), c = (k2·W, k3·H), inv_f = (1/f.x, 1/f.y) precomputed.
struct PinholeCamera {
  float fx = 0, fy = 0, cx = 0, cy = 0, inv_fx = 0, inv_fy = 0;
  int32_t width = 0, height = 0;

  static PinholeCamera from_normalized(const NormalizedIntrinsics& k, int32_t width,
                                       int32_t height);
  /// Ray (X/Z, Y/Z) of the centre of pixel (x, y): ((x+0.5 − cx)·inv_fx, (y+0.5 − cy)·inv_fy).
  Eigen::Vector2f pixel_ray(int32_t x, int32_t y) const;
  /// Continuous 0.5-centred image coordinates of a camera point: (fx·(X/Z) + cx, fy·(Y/Z) + cy).
  Eigen::Vector2f project(const Eigen::Vector3f& p) const;
  /// Point at metric z-depth `z` through the centre of pixel (x, y).
  Eigen::Vector3f unproject(int32_t x, int32_t y, float z) const;
};

}  // namespace geometry
}  // namespace deeptam

#endif  // DEEPTAM_GEOMETRY_CAMERA_H_
