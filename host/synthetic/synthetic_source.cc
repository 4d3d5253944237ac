#include "host/synthetic/synthetic_source.h"

#include <cmath>
#include <utility>

#include "host/synthetic/rng.h"
#include "host/synthetic/rotation.h"

namespace deeptam {
namespace synthetic {

uint64_t scene_seed(uint64_t seed, int scene) {
  return hash3(seed, 1, static_cast<uint64_t>(scene));
}
uint64_t trajectory_seed(uint64_t seed, int scene) {
  return hash3(seed, 2, static_cast<uint64_t>(scene));
}
uint64_t frame_noise_key(uint64_t seed, int scene, int index) {
  return hash3(hash3(seed, 3, static_cast<uint64_t>(scene)), static_cast<uint64_t>(index), 0);
}

namespace {

bool valid(const SyntheticConfig& c) {
  return c.width > 0 && c.height > 0 && c.scenes >= 0 && c.frames >= 0 &&
         c.procedural_textures >= 1 && c.procedural_size >= 16 &&
         (c.procedural_size & (c.procedural_size - 1)) == 0 && c.trajectory.fps > 0 &&
         (c.intrinsics.fx == 0 || (c.intrinsics.fx > 0 && c.intrinsics.fy > 0));
}

}  // namespace

void depth_to_u16(const float* depth, size_t n, double factor, uint16_t* out) {
  for (size_t p = 0; p < n; ++p) {
    const double v = std::floor(static_cast<double>(depth[p]) * factor + 0.5);
    out[p] = (depth[p] > 0.0f && v <= 65535.0) ? static_cast<uint16_t>(v) : 0;
  }
}

void exposure_poses(const Trajectory& trajectory, int index, double fraction, int count,
                    Eigen::Isometry3d* out) {
  const int frames = static_cast<int>(trajectory.c2w.size());
  const Eigen::Isometry3d& Ti = trajectory.c2w[static_cast<size_t>(index)];
  for (int j = 0; j < count; ++j) {
    const double s = fraction * ((j + 0.5) / count - 0.5);
    int n = s >= 0 ? index + 1 : index - 1;
    if (n < 0 || n >= frames) n = 2 * index - n;  // the other neighbour: extrapolate
    if (n < 0 || n >= frames) {                   // a single frame: nothing to blur along
      out[j] = Ti;
      continue;
    }
    const double a = s / static_cast<double>(n - index);  // step towards frame n, in frames
    const Eigen::Isometry3d& Tn = trajectory.c2w[static_cast<size_t>(n)];
    double rel_angle;
    Eigen::Vector3d rel_axis;
    angle_axis_of(Ti.linear().transpose() * Tn.linear(), &rel_angle, &rel_axis);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Ti.linear() * rotation_about(a * rel_angle, rel_axis);
    T.translation() = Ti.translation() + a * (Tn.translation() - Ti.translation());
    out[j] = T;
  }
}

Status SyntheticSource::build_textures(const SyntheticConfig& config, TextureLibrary* out,
                                       int* skipped) {
  if (!valid(config) || !out) return Status::kInvalidArgument;
  out->add_procedural(hash3(config.seed, 0, 0), config.procedural_textures, config.procedural_size);
  if (!config.texture_dir.empty()) {
    int loaded = 0;
    DEEPTAM_RETURN_IF_ERROR(
        out->add_folder(config.texture_dir.c_str(), config.photo_size, &loaded, skipped));
  }
  return Status::kOk;
}

Status SyntheticSource::open(const SyntheticConfig& config) {
  auto lib = std::make_unique<TextureLibrary>();
  int skipped = 0;
  DEEPTAM_RETURN_IF_ERROR(build_textures(config, lib.get(), &skipped));
  DEEPTAM_RETURN_IF_ERROR(open(config, lib.get()));
  own_textures_ = std::move(lib);
  photos_skipped_ = skipped;
  return Status::kOk;
}

Status SyntheticSource::open(const SyntheticConfig& config, const TextureLibrary* textures) {
  if (!valid(config) || !textures || textures->size() == 0) return Status::kInvalidArgument;
  config_ = config;
  k_ = config.intrinsics.fx > 0 ? config.intrinsics
                                : canonical_intrinsics(config.width, config.height);
  k_.width = config.width;
  k_.height = config.height;
  own_textures_.reset();
  textures_ = textures;
  if (config.threads > 1) {
    executor_ = std::make_unique<ThreadPool>(config.threads);
  } else {
    executor_ = std::make_unique<SerialExecutor>();
  }
  if (config.render.motion_blur > 0.0f && config.render.blur_samples > 0) {
    sub_poses_.resize(static_cast<size_t>(config.render.blur_samples));
  }
  scene_.reset();
  current_ = -1;
  next_scene_ = next_index_ = 0;
  return Status::kOk;
}

Status SyntheticSource::load_scene(int scene) {
  if (!textures_ || scene < 0) return Status::kInvalidArgument;
  if (scene == current_) return Status::kOk;
  scene_ = std::make_unique<Scene>(textures_);
  generate_scene(scene_seed(config_.seed, scene), config_.scene, scene_.get());
  generate_trajectory(trajectory_seed(config_.seed, scene), *scene_, config_.trajectory,
                      config_.frames, &trajectory_);
  DEEPTAM_RETURN_IF_ERROR(renderer_.prepare(scene_.get(), k_, config_.render));
  current_ = scene;
  return Status::kOk;
}

Status SyntheticSource::render(int scene, int index, Frame* frame) {
  if (!frame || !frame->rgb || !frame->depth || index < 0 || index >= config_.frames) {
    return Status::kInvalidArgument;
  }
  DEEPTAM_RETURN_IF_ERROR(load_scene(scene));
  const size_t i = static_cast<size_t>(index);
  frame->scene = scene;
  frame->index = index;
  frame->timestamp = trajectory_.timestamp[i];
  frame->T_c2w = trajectory_.c2w[i];
  frame->intrinsics = k_;
  frame->exposure = trajectory_.exposure[i];
  FrameView view;
  view.rgb = frame->rgb;
  view.depth = frame->depth;
  view.face = frame->face;
  const bool blur = config_.render.motion_blur > 0.0f && sub_poses_.size() > 0;
  if (blur)
    exposure_poses(trajectory_, index, config_.render.motion_blur,
                   static_cast<int>(sub_poses_.size()), sub_poses_.data());
  return renderer_.render(frame->T_c2w, config_.render, frame->exposure,
                          frame_noise_key(config_.seed, scene, index), view, executor_.get(),
                          blur ? sub_poses_.data() : nullptr,
                          blur ? static_cast<int>(sub_poses_.size()) : 0);
}

bool SyntheticSource::next(Frame* frame) {
  if (next_index_ >= config_.frames) {
    next_index_ = 0;
    ++next_scene_;
  }
  if (next_scene_ >= config_.scenes || config_.frames == 0) return false;
  if (render(next_scene_, next_index_, frame) != Status::kOk) return false;
  ++next_index_;
  return true;
}

}  // namespace synthetic
}  // namespace deeptam
