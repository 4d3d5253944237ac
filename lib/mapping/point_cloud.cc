// Keyframe point clouds and their PLY serialization (point_cloud.h).
#include "deeptam/mapping/point_cloud.h"

#include <cmath>
#include <cstdio>
#include <cstring>

namespace deeptam {
namespace mapping {
namespace {

// Header of a PLY with n vertices into buf (at least 160 bytes); returns its length.
size_t ply_header(size_t n, char* buf, size_t cap) {
  const int len = std::snprintf(buf, cap,
                                "ply\nformat binary_little_endian 1.0\n"
                                "comment deeptam keyframe point cloud (world frame, metres)\n"
                                "element vertex %llu\n"
                                "property float x\nproperty float y\nproperty float z\n"
                                "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                                "end_header\n",
                                static_cast<unsigned long long>(n));
  return len > 0 ? static_cast<size_t>(len) : 0;
}

constexpr size_t kHeaderCap = 320;
constexpr size_t kVertexBytes = 15;

// Little-endian float bytes, whatever the host order.
void put_f32(float v, uint8_t* o) {
  uint32_t u = 0;
  std::memcpy(&u, &v, 4);
  o[0] = static_cast<uint8_t>(u);
  o[1] = static_cast<uint8_t>(u >> 8);
  o[2] = static_cast<uint8_t>(u >> 16);
  o[3] = static_cast<uint8_t>(u >> 24);
}

}  // namespace

Status keyframe_point_cloud(const float* inverse_depth, const uint8_t* rgb, int32_t w, int32_t h,
                            const geometry::NormalizedIntrinsics& k,
                            const geometry::Se3& world_to_camera, float max_depth_m,
                            ColouredPoint* out, size_t capacity, size_t* count) {
  if (inverse_depth == nullptr || rgb == nullptr || out == nullptr || count == nullptr || w < 1 ||
      h < 1) {
    return Status::kInvalidArgument;
  }
  *count = 0;
  const geometry::PinholeCamera cam = geometry::PinholeCamera::from_normalized(k, w, h);
  const Eigen::Matrix3d Rt = world_to_camera.R.transpose();  // camera → world rotation
  const Eigen::Vector3d c = -(Rt * world_to_camera.t);       // camera centre in the world
  size_t n = 0;
  for (int32_t y = 0; y < h; ++y) {
    for (int32_t x = 0; x < w; ++x) {
      const size_t p = static_cast<size_t>(y) * static_cast<size_t>(w) + static_cast<size_t>(x);
      const float inv = inverse_depth[p];
      if (!std::isfinite(inv) || !(inv > 0.0f)) continue;
      const float z = 1.0f / inv;
      if (!std::isfinite(z) || (max_depth_m > 0.0f && z > max_depth_m)) continue;
      if (n == capacity) return Status::kInvalidArgument;
      const Eigen::Vector3d pw = Rt * cam.unproject(x, y, z).cast<double>() + c;
      ColouredPoint& o = out[n++];
      o.x = static_cast<float>(pw.x());
      o.y = static_cast<float>(pw.y());
      o.z = static_cast<float>(pw.z());
      o.r = rgb[3 * p];
      o.g = rgb[3 * p + 1];
      o.b = rgb[3 * p + 2];
    }
  }
  *count = n;
  return Status::kOk;
}

size_t ply_bytes(size_t n) {
  char header[kHeaderCap];
  return ply_header(n, header, sizeof header) + n * kVertexBytes;
}

Status write_ply(const ColouredPoint* points, size_t n, uint8_t* buf, size_t capacity,
                 size_t* written) {
  if (buf == nullptr || written == nullptr || (points == nullptr && n > 0)) {
    return Status::kInvalidArgument;
  }
  char header[kHeaderCap];
  const size_t hl = ply_header(n, header, sizeof header);
  if (hl == 0 || capacity < hl + n * kVertexBytes) return Status::kInvalidArgument;
  std::memcpy(buf, header, hl);
  uint8_t* o = buf + hl;
  for (size_t i = 0; i < n; ++i, o += kVertexBytes) {
    put_f32(points[i].x, o);
    put_f32(points[i].y, o + 4);
    put_f32(points[i].z, o + 8);
    o[12] = points[i].r;
    o[13] = points[i].g;
    o[14] = points[i].b;
  }
  *written = hl + n * kVertexBytes;
  return Status::kOk;
}

}  // namespace mapping
}  // namespace deeptam
