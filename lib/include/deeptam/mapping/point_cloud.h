// Keyframe depth as a coloured point cloud (`deeptam run --export-ply`, docs/mapping.md
// "Point clouds"): one point per valid pixel, in world coordinates, serialized as binary
// little-endian PLY into a caller buffer (lib/ writes no files).
#ifndef DEEPTAM_MAPPING_POINT_CLOUD_H_
#define DEEPTAM_MAPPING_POINT_CLOUD_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/geometry/camera.h"
#include "deeptam/geometry/se3.h"
#include "deeptam/status.h"

namespace deeptam {
namespace mapping {

/// One point: world coordinates (m) and its keyframe colour.
struct ColouredPoint {
  float x = 0, y = 0, z = 0;
  uint8_t r = 0, g = 0, b = 0;
};

/// Unprojects every pixel of `inverse_depth` (w×h, m⁻¹) whose inverse depth is finite and
/// > 0 and whose depth is <= max_depth_m (0 = no limit) through the centre of the pixel
/// (geometry::PinholeCamera of `k` at w×h), moves it to the world with the inverse of
/// `world_to_camera`, and colours it from `rgb` (u8 w×h×3, the same grid). Writes at most
/// `capacity` points in raster order into `out`; *count = points written. kInvalidArgument for
/// null pointers, w or h < 1, or capacity < the valid pixel count (nothing useful written then).
/// Pure, no allocation.
Status keyframe_point_cloud(const float* inverse_depth, const uint8_t* rgb, int32_t w, int32_t h,
                            const geometry::NormalizedIntrinsics& k,
                            const geometry::Se3& world_to_camera, float max_depth_m,
                            ColouredPoint* out, size_t capacity, size_t* count);

/// Bytes of the binary PLY of n points (header + 15 bytes per point).
size_t ply_bytes(size_t n);

/// Binary little-endian PLY 1.0: `element vertex n` with `float x, y, z` and `uchar red,
/// green, blue` (15 bytes per vertex, no faces), the format MeshLab / CloudCompare / Open3D
/// read. kInvalidArgument when buf is null or capacity < ply_bytes(n). *written = bytes.
Status write_ply(const ColouredPoint* points, size_t n, uint8_t* buf, size_t capacity,
                 size_t* written);

}  // namespace mapping
}  // namespace deeptam

#endif  // DEEPTAM_MAPPING_POINT_CLOUD_H_
