// The keyframe files of `deeptam run`'s mapping modes (cli/run_common.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "cli/run_common.h"
#include "cli/sequence_helpers.h"
#include "deeptam/mapping/point_cloud.h"
#include "host/io/durable_file.h"
#include "host/io/image_io.h"

namespace deeptam {
namespace cli {
namespace {

// Inverse depth (m⁻¹) → u16 millimetres; 0 for invalid and for depth beyond 65.535 m.
uint16_t inverse_depth_to_mm(float inv) {
  if (!(inv > 0) || !std::isfinite(inv)) return 0;
  const double mm = 1000.0 / static_cast<double>(inv);
  if (!(mm >= 0.5) || mm > 65535.0) return 0;
  return static_cast<uint16_t>(std::lround(mm));
}

// A jet-like colour map of inverse depth over [0, max]: near = red, far = blue, invalid = black.
void colour_map(const float* inv, size_t n, std::vector<uint8_t>* rgb) {
  float hi = 0;
  for (size_t i = 0; i < n; ++i) {
    if (std::isfinite(inv[i]) && inv[i] > hi) hi = inv[i];
  }
  if (hi <= 0) hi = 1;
  rgb->assign(n * 3, 0);
  for (size_t i = 0; i < n; ++i) {
    if (!(inv[i] > 0) || !std::isfinite(inv[i])) continue;
    const double v = std::min(1.0, static_cast<double>(inv[i] / hi));
    const double r = std::clamp(1.5 - std::fabs(4.0 * v - 3.0), 0.0, 1.0);
    const double g = std::clamp(1.5 - std::fabs(4.0 * v - 2.0), 0.0, 1.0);
    const double b = std::clamp(1.5 - std::fabs(4.0 * v - 1.0), 0.0, 1.0);
    (*rgb)[3 * i] = static_cast<uint8_t>(255 * r);
    (*rgb)[3 * i + 1] = static_cast<uint8_t>(255 * g);
    (*rgb)[3 * i + 2] = static_cast<uint8_t>(255 * b);
  }
}

// PLY_DIR/NAME.ply: the keyframe's coloured point cloud in world coordinates.
Status write_keyframe_ply(const std::string& path, int64_t frame_index, const float* inv,
                          const uint8_t* rgb, const geometry::Se3& world_to_camera,
                          const geometry::NormalizedIntrinsics& k, int W, int H,
                          std::string* error) {
  const size_t P = static_cast<size_t>(W) * static_cast<size_t>(H);
  // The PNG's validity: depth up to 65.535 m.
  std::vector<mapping::ColouredPoint> pts(P);
  size_t n = 0;
  if (mapping::keyframe_point_cloud(inv, rgb, W, H, k, world_to_camera, 65.535f, pts.data(),
                                    pts.size(), &n) != Status::kOk) {
    *error = "point cloud of keyframe " + std::to_string(frame_index) + " failed";
    return Status::kInternal;
  }
  std::vector<uint8_t> buf(mapping::ply_bytes(n));
  size_t bytes = 0;
  if (mapping::write_ply(pts.data(), n, buf.data(), buf.size(), &bytes) != Status::kOk) {
    *error = "PLY serialization of keyframe " + std::to_string(frame_index) + " failed";
    return Status::kInternal;
  }
  return io::write_file_atomic(path, buf.data(), bytes, error);
}

}  // namespace

const char* resolution_name(mapping::CostVolumeResolution r) {
  return r == mapping::CostVolumeResolution::kHalf ? "half" : "full";
}

void cost_volume_from_model(const ModelView& fb, int W, int H, mapping::CostVolumeConfig* cv) {
  cv->labels = meta_int(fb, "labels", 32);
  cv->width = W;
  cv->height = H;
  const char* res = fb.meta("resolution");
  int mw = 0, mh = 0;
  if (res != nullptr) std::sscanf(res, "%dx%d", &mw, &mh);
  mapping::CostVolumeConfig half = *cv;
  half.resolution = mapping::CostVolumeResolution::kHalf;
  cv->resolution = (mw == half.net_width() && mh == half.net_height())
                       ? mapping::CostVolumeResolution::kHalf
                       : mapping::CostVolumeResolution::kFull;
}

Status write_keyframe(const RunOptions& o, const std::string& kf_dir, int64_t frame_index,
                      const float* inv, const uint8_t* rgb, const geometry::Se3& world_to_camera,
                      const geometry::NormalizedIntrinsics& k, int W, int H, std::string* error) {
  const size_t P = static_cast<size_t>(W) * static_cast<size_t>(H);
  std::vector<uint16_t> mm(P);
  std::vector<uint8_t> preview;
  for (size_t i = 0; i < P; ++i) mm[i] = inverse_depth_to_mm(inv[i]);
  char name[64];
  std::snprintf(name, sizeof name, "/%06lld", static_cast<long long>(frame_index));
  DEEPTAM_RETURN_IF_ERROR(synthetic::write_png_gray16((kf_dir + name + ".depth.png").c_str(),
                                                      mm.data(), W, H, 3, error));
  colour_map(inv, P, &preview);
  DEEPTAM_RETURN_IF_ERROR(synthetic::write_png_rgb8((kf_dir + name + ".preview.png").c_str(),
                                                    preview.data(), W, H, 3, error));
  if (o.export_ply.empty()) return Status::kOk;
  return write_keyframe_ply(o.export_ply + name + ".ply", frame_index, inv, rgb, world_to_camera, k,
                            W, H, error);
}

}  // namespace cli
}  // namespace deeptam
