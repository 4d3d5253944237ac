#include "host/synthetic/settings.h"

#include <cstdio>

namespace deeptam {
namespace synthetic {

Status make_config(const SyntheticSettings& s, SyntheticConfig* out, std::string* error) {
  SyntheticConfig cfg;
  if (std::sscanf(s.size.c_str(), "%dx%d", &cfg.width, &cfg.height) != 2 || cfg.width <= 0 ||
      cfg.height <= 0) {
    if (error) *error = "size must be WxH, got '" + s.size + "'";
    return Status::kInvalidArgument;
  }
  cfg.seed = s.seed;
  cfg.scenes = s.scenes;
  cfg.frames = s.frames;
  cfg.texture_dir = s.textures;
  cfg.threads = s.threads;
  if (!s.intrinsics.empty() &&
      std::sscanf(s.intrinsics.c_str(), "%lf,%lf,%lf,%lf", &cfg.intrinsics.fx, &cfg.intrinsics.fy,
                  &cfg.intrinsics.cx, &cfg.intrinsics.cy) != 4) {
    if (error) *error = "intrinsics must be fx,fy,cx,cy";
    return Status::kInvalidArgument;
  }
  if (!parse_trajectory_kind(s.trajectory.c_str(), &cfg.trajectory.kind)) {
    if (error) *error = "unknown trajectory '" + s.trajectory + "'";
    return Status::kInvalidArgument;
  }
  cfg.trajectory.fps = s.fps;
  cfg.trajectory.max_speed = s.max_speed;
  cfg.trajectory.max_angular_deg = s.max_angular;
  cfg.trajectory.exact_limits = s.exact_limits;
  cfg.trajectory.shake = s.shake;
  cfg.trajectory.exposure_variation = s.clean ? 0.0 : s.exposure_variation;
  cfg.render = s.clean ? clean_render_options() : RenderOptions();
  cfg.render.mipmap = !s.no_mipmap;
  cfg.render.shading = !s.no_shading;
  if (!s.clean) {
    cfg.render.vignetting = s.vignetting;
    cfg.render.read_noise = s.read_noise;
    cfg.render.shot_noise = s.shot_noise;
  }
  cfg.render.depth_noise = s.depth_noise;
  cfg.render.depth_holes = s.depth_holes;
  cfg.render.min_depth = s.min_depth;
  cfg.render.max_depth = s.max_depth;
  if (!parse_depth_sensor(s.sensor.c_str(), &cfg.render.depth_sensor)) {
    if (error)
      *error =
          "unknown depth sensor '" + s.sensor + "' (exact, structured-light, tof, active-stereo)";
    return Status::kInvalidArgument;
  }
  // Each sensor's working range and misregistration, unless given.
  struct Defaults {
    float near, far;
    int shift_x;
  };
  const Defaults d =
      cfg.render.depth_sensor == DepthSensor::kStructuredLight ? Defaults{0.45f, 4.5f, 2}
      : cfg.render.depth_sensor == DepthSensor::kTimeOfFlight  ? Defaults{0.25f, 5.5f, 1}
      : cfg.render.depth_sensor == DepthSensor::kActiveStereo  ? Defaults{0.2f, 6.0f, 0}
                                                               : Defaults{0.0f, 0.0f, 0};
  if (cfg.render.depth_sensor == DepthSensor::kStructuredLight) {
    cfg.render.depth_noise = cfg.render.depth_holes = true;
  }
  if (cfg.render.min_depth == 0.0f) cfg.render.min_depth = d.near;
  if (cfg.render.max_depth == 0.0f) cfg.render.max_depth = d.far;
  cfg.render.depth_shift_x = d.shift_x;
  if (!s.depth_shift.empty() &&
      std::sscanf(s.depth_shift.c_str(), "%d,%d", &cfg.render.depth_shift_x,
                  &cfg.render.depth_shift_y) != 2) {
    if (error) *error = "depth-shift must be DX,DY (pixels), got '" + s.depth_shift + "'";
    return Status::kInvalidArgument;
  }
  if (!(s.depth_hole_fraction >= 0.0f && s.depth_hole_fraction <= 0.95f)) {
    if (error) *error = "depth-hole-fraction must be in [0, 0.95]";
    return Status::kInvalidArgument;
  }
  cfg.render.depth_hole_fraction = s.depth_hole_fraction;
  if (!(s.motion_blur >= 0.0f && s.motion_blur <= 1.0f)) {
    if (error) *error = "motion-blur must be an exposure fraction in [0, 1]";
    return Status::kInvalidArgument;
  }
  if (s.blur_samples < 2 || s.blur_samples > 64) {
    if (error) *error = "blur-samples must be in [2, 64]";
    return Status::kInvalidArgument;
  }
  if (s.supersample < 1 || s.supersample > 4) {
    if (error) *error = "supersample must be 1, 2, 3 or 4";
    return Status::kInvalidArgument;
  }
  cfg.render.motion_blur = s.motion_blur;
  cfg.render.blur_samples = s.blur_samples;
  cfg.render.ao = s.ao;
  cfg.render.supersample = s.supersample;
  *out = cfg;
  return Status::kOk;
}

}  // namespace synthetic
}  // namespace deeptam
