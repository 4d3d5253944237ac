// SyntheticSource: a frame source over generated scenes and trajectories (the training-data
// factory). Frame k of scene s depends only on (seed, s, k) and the texture folder's contents.
#ifndef DEEPTAM_HOST_SYNTHETIC_SYNTHETIC_SOURCE_H_
#define DEEPTAM_HOST_SYNTHETIC_SYNTHETIC_SOURCE_H_

#include <cstdint>
#include <memory>
#include <string>

#include <Eigen/Geometry>

#include "deeptam/status.h"
#include "host/synthetic/executor.h"
#include "host/synthetic/renderer.h"
#include "host/synthetic/scene.h"
#include "host/synthetic/trajectory.h"

namespace deeptam {
namespace synthetic {

struct SyntheticConfig {
  uint64_t seed = 0;
  int scenes = 1;    ///< number of sequences
  int frames = 100;  ///< frames per scene
  int width = 320, height = 240;
  Intrinsics intrinsics;    ///< fx == 0: canonical intrinsics at width x height
  std::string texture_dir;  ///< empty: procedural textures only
  int procedural_textures = 36;
  int procedural_size = 256;  ///< texels, power of two
  int photo_size = 512;       ///< photos are resampled to at most this (power of two)
  int threads = 1;            ///< row-band threads per render (results do not depend on it)
  RenderOptions render;
  TrajectoryParams trajectory;
  SceneParams scene;
};

/// One frame in caller-owned buffers. rgb (W*H*3) and depth (W*H, metres, 0 = invalid) are
/// required; face (W*H) is optional.
struct Frame {
  uint8_t* rgb = nullptr;
  float* depth = nullptr;
  int32_t* face = nullptr;
  int scene = 0, index = 0;
  double timestamp = 0;                                     ///< seconds: index / fps
  Eigen::Isometry3d T_c2w = Eigen::Isometry3d::Identity();  ///< camera-to-world
  Intrinsics intrinsics;
  float exposure = 1.0f;  ///< the auto-exposure gain that was applied
  /// World-to-camera pose (the drivers' convention, docs/design.md 2.4).
  Eigen::Isometry3d T_w2c() const { return T_c2w.inverse(); }
};

class SyntheticSource {
 public:
  /// Validates the configuration and builds the texture library (loads the folder if set).
  /// Allocates. kInvalidArgument for bad sizes or an unreadable texture folder.
  Status open(const SyntheticConfig& config);
  /// As open(), but borrows a texture library built by build_textures() with the same config
  /// (shared read-only between sources on several threads). `textures` must outlive the source.
  Status open(const SyntheticConfig& config, const TextureLibrary* textures);
  /// Builds the texture library open() would build. *skipped counts unreadable photos.
  static Status build_textures(const SyntheticConfig& config, TextureLibrary* out, int* skipped);

  /// Renders the next frame (scene-major order) into *frame. Returns false after the last one.
  /// Builds each scene (allocation) when its first frame is requested; the frames themselves
  /// render without heap allocation.
  bool next(Frame* frame);

  /// Random access: renders frame `index` of scene `scene` (switching scenes rebuilds the scene).
  Status render(int scene, int index, Frame* frame);

  /// Builds scene `scene` and its trajectory without rendering (e.g. to read the poses).
  Status load_scene(int scene);

  const SyntheticConfig& config() const { return config_; }
  const Intrinsics& intrinsics() const { return k_; }
  const TextureLibrary& textures() const { return *textures_; }
  int photo_textures_skipped() const { return photos_skipped_; }
  /// The current scene and trajectory (after load_scene / render / next).
  const Scene* scene() const { return scene_.get(); }
  const Trajectory& trajectory() const { return trajectory_; }
  int current_scene() const { return current_; }

 private:
  SyntheticConfig config_;
  Intrinsics k_;
  std::unique_ptr<TextureLibrary> own_textures_;
  const TextureLibrary* textures_ = nullptr;
  std::unique_ptr<Scene> scene_;
  std::unique_ptr<Executor> executor_;
  Trajectory trajectory_;
  Renderer renderer_;
  HeapArray<Eigen::Isometry3d> sub_poses_;  // motion blur: poses over the exposure
  int current_ = -1;
  int next_scene_ = 0, next_index_ = 0;
  int photos_skipped_ = 0;
};

/// Motion blur: `count` camera poses spread evenly over an exposure of `fraction` frame
/// intervals centred on frame `index` (offsets fraction * ((j + 0.5) / count - 0.5)). Between
/// sampled frames the rotation is interpolated on the geodesic and the translation linearly
/// (towards the next frame for positive offsets, the previous one for negative; extrapolated
/// from the one neighbour at the ends of the sequence).
void exposure_poses(const Trajectory& trajectory, int index, double fraction, int count,
                    Eigen::Isometry3d* out);

/// TUM depth factor: PNG value / 5000 = metres (13.1 m at most).
constexpr double kTumDepthFactor = 5000.0;

/// Metres to 16-bit TUM depth: round(z * factor); 0 for invalid (z <= 0) or unrepresentable
/// depth. The one conversion used by the CLI and the Python module.
void depth_to_u16(const float* depth, size_t n, double factor, uint16_t* out);

/// Seeds derived from the run seed (documented so other implementations can match them).
uint64_t scene_seed(uint64_t seed, int scene);
uint64_t trajectory_seed(uint64_t seed, int scene);
uint64_t frame_noise_key(uint64_t seed, int scene, int index);

}  // namespace synthetic
}  // namespace deeptam

#endif  // DEEPTAM_HOST_SYNTHETIC_SYNTHETIC_SOURCE_H_
