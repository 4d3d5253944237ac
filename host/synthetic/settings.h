// User-facing settings of the synthetic renderer (the `deeptam render` options), shared by the
// CLI and the Python module so both build exactly the same SyntheticConfig.
#ifndef DEEPTAM_HOST_SYNTHETIC_SETTINGS_H_
#define DEEPTAM_HOST_SYNTHETIC_SETTINGS_H_

#include <cstdint>
#include <string>

#include "deeptam/status.h"
#include "host/synthetic/synthetic_source.h"

namespace deeptam {
namespace synthetic {

struct SyntheticSettings {
  int scenes = 1;
  int frames = 100;
  std::string size = "320x240";
  uint64_t seed = 0;
  std::string textures;
  int threads = 1;  ///< row threads per render
  std::string trajectory = "mixed";
  double fps = 30.0;
  double max_speed = 1.0;
  double max_angular = 90.0;
  bool exact_limits = false;  ///< move at --max-speed / --max-angular, not a random share
  double shake = 1.0;
  double exposure_variation = 0.15;
  std::string intrinsics;  ///< "fx,fy,cx,cy" (pixels, 0.5-centred); empty = canonical
  bool no_mipmap = false;
  bool no_shading = false;
  bool clean = false;  ///< no colour sensor effects (noise, vignetting, exposure)
  float vignetting = 0.25f;
  float read_noise = 1.0f;
  float shot_noise = 0.04f;
  bool depth_noise = false;
  bool depth_holes = false;
  float min_depth = 0.0f;  ///< 0: the sensor's own (exact: no limit)
  float max_depth = 0.0f;  ///< 0: the sensor's own (exact: no limit)
  /// Depth sensor model (DepthSensor names: exact, structured-light, tof, active-stereo).
  std::string sensor = "exact";
  float depth_hole_fraction = 0.0f;  ///< share of blob-shaped depth dropouts, [0, 0.95]
  std::string depth_shift;           ///< "DX,DY" colour-depth misregistration; empty: the sensor's
  // Optional effects (off by default; depth is unchanged by them).
  float motion_blur = 0.0f;  ///< exposure as a fraction of the frame interval, [0, 1]
  int blur_samples = 5;      ///< sub-frame renders per frame with motion blur, [2, 64]
  bool ao = false;           ///< screen-space ambient occlusion
  int supersample = 1;       ///< S x S colour samples per pixel, [1, 4]
};

/// Builds the configuration. kInvalidArgument (with a message in *error) for a bad size,
/// intrinsics string, trajectory name or out-of-range effect option.
Status make_config(const SyntheticSettings& s, SyntheticConfig* out, std::string* error);

}  // namespace synthetic
}  // namespace deeptam

#endif  // DEEPTAM_HOST_SYNTHETIC_SETTINGS_H_
