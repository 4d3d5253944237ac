#include "ports/capture/synthetic/settings.h"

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
