// Camera trajectories through a scene's free space: smooth handheld paths, pure rotations,
// forward motion and shaky handheld, with speed limits (metres/s, degrees/s).
#ifndef DEEPTAM_HOST_SYNTHETIC_TRAJECTORY_H_
#define DEEPTAM_HOST_SYNTHETIC_TRAJECTORY_H_

#include <cstdint>

#include <Eigen/Geometry>

#include "host/synthetic/scene.h"

namespace deeptam {
namespace synthetic {

enum class TrajectoryKind : uint8_t {
  kMixed = 0,  ///< pick one of the kinds below per scene (handheld 50 %, the others 1/6 each)
  kHandheld,   ///< smooth translation + rotation, light shake
  kRotation,   ///< camera centre fixed, rotation only
  kForward,    ///< moving along the viewing direction
  kShake,      ///< handheld with strong high-frequency shake
  kStill,      ///< a camera standing still (exposure still varies); never picked by kMixed
};

/// Name of a kind ("mixed", "handheld", "rotation", "forward", "shake", "still").
const char* trajectory_kind_name(TrajectoryKind k);
/// Parses a name; returns false when unknown.
bool parse_trajectory_kind(const char* name, TrajectoryKind* out);

struct TrajectoryParams {
  TrajectoryKind kind = TrajectoryKind::kMixed;
  double fps = 30.0;                 ///< frame rate: timestamps are i / fps
  double max_speed = 1.0;            ///< m/s; each scene draws its limit in [0.05, 1] x this
  double max_angular_deg = 90.0;     ///< deg/s; each scene draws its limit in [0.05, 1] x this
  bool exact_limits = false;         ///< the limits are max_speed and max_angular_deg themselves
  double shake = 1.0;                ///< shake amplitude scale (0 = none)
  double exposure_variation = 0.15;  ///< relative std of the smooth auto-exposure gain (0 = none)
};

/// A sampled trajectory. Poses are camera-to-world (x right, y down, z forward).
struct Trajectory {
  TrajectoryKind kind = TrajectoryKind::kHandheld;
  HeapArray<Eigen::Isometry3d> c2w;
  HeapArray<double> timestamp;
  HeapArray<float> exposure;  ///< per-frame gain factor (1 = nominal)
  double speed_limit = 0, angular_limit_deg = 0;
};

/// Generates `frames` poses through `scene` from `seed`. Deterministic.
void generate_trajectory(uint64_t seed, const Scene& scene, const TrajectoryParams& params,
                         int frames, Trajectory* out);

}  // namespace synthetic
}  // namespace deeptam

#endif  // DEEPTAM_HOST_SYNTHETIC_TRAJECTORY_H_
