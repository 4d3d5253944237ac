// Tracker: coarse-to-fine camera tracking against a keyframe (docs/design.md §5.1, §5.4, §5.5,
// §6), the keyframe policy (§6.4) and the sequence driver (§6.3). docs/tracking.md describes the
// algorithm, the conventions, the quality signal and the failure rule.
//
//   const deeptam::ModelView models[3] = {level1, level2, level3};   // any precision
//   size_t bytes = 0;
//   DEEPTAM_RETURN_IF_ERROR(deeptam::tracking::Tracker::required_arena_bytes(
//       models, deeptam::default_kernels(), deeptam::default_kernels().runnable, {}, &bytes));
//   // one 64-byte aligned allocation of `bytes` at start-up (or a static array)
//   deeptam::tracking::Tracker tracker;
//   DEEPTAM_RETURN_IF_ERROR(tracker.init(models, deeptam::default_kernels(), {arena, bytes}));
//   DEEPTAM_RETURN_IF_ERROR(tracker.set_keyframe(key_image, key_inverse_depth, world_to_key));
//   deeptam::tracking::TrackResult r;
//   DEEPTAM_RETURN_IF_ERROR(tracker.track(image, world_to_guess, &r));   // no heap allocation
//
// Poses are world-to-camera (X_cam = R·X_world + t, §2.4). Relative poses map keyframe-camera to
// current-camera coordinates (T_KC = T_C ∘ T_K⁻¹). Increments are applied on the left, in the
// frame of the virtual (guess) camera (§4.6): T_next = δT ∘ T_prev.
#ifndef DEEPTAM_TRACKING_TRACKER_H_
#define DEEPTAM_TRACKING_TRACKER_H_

#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "deeptam/engine.h"
#include "deeptam/error.h"
#include "deeptam/geometry/camera.h"
#include "deeptam/geometry/rotation.h"
#include "deeptam/geometry/se3.h"
#include "deeptam/geometry/tracking_input.h"
#include "deeptam/kernel_abi.h"
#include "deeptam/model.h"
#include "deeptam/status.h"

namespace deeptam {
namespace tracking {

/// Tracking levels (1: coarse, 80×60 … 3: fine, 320×240 for 320×240 frames).
constexpr int32_t kNumLevels = 3;
/// Passes of the level stack per frame by default (TrackerOptions::iterations); each pass starts
/// from the pose the previous one reached. The reference driver ran 1 (§12.13); why the shipped
/// levels use 2, with the measured drift, is in docs/tracking.md.
constexpr int32_t kDefaultPasses = 2;
/// Pose hypotheses per level (§5.4).
constexpr int32_t kNumHypotheses = 64;
/// The network's raw motion_predict is multiplied by this to give δξ_j = (r, t) (§5.4).
constexpr float kMotionScale = 0.1f;
/// The reference adds kCovarianceEpsilon·I₆ to the hypothesis covariance (§5.4, §12.11). The
/// Tracker reports the covariance WITHOUT it; add it yourself for parity with the graph output.
constexpr double kCovarianceEpsilon = 0.1;

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

/// What one level sees, handed to a MotionEstimator. Pointers are valid during the call only.
struct LevelInputs {
  int32_t level = 0;              ///< 1..3
  int32_t width = 0, height = 0;  ///< the level's size (80×60, 160×120, 320×240)
  /// NHWC float32 [1,H,W,14] / [1,H,W,2] from geometry::build_tracking_input (non-finite → 0).
  const float* flow_input = nullptr;
  const float* depth_input = nullptr;
  /// The level's input guess keyframe → virtual camera (what the keyframe was rendered at).
  geometry::RelativePose guess;
};

/// The per-level pose estimator the Tracker calls. The default is the level's network (an
/// internal implementation over Engine); tests substitute an oracle. Implementations must not
/// allocate if the caller wants a heap-free track().
class MotionEstimator {
 public:
  virtual ~MotionEstimator() = default;
  /// Writes kNumHypotheses pose increments δξ_j = (r_x, r_y, r_z, t_x, t_y, t_z) (rad, m; already
  /// scaled, i.e. 0.1 · motion_predict), row j at hypotheses[6·j], each expressed in the frame of
  /// the guess camera (the Tracker applies their mean as δT ∘ guess).
  virtual Status estimate(const LevelInputs& inputs, float* hypotheses) = 0;
};

/// Tracking-quality thresholds and the failure rule (docs/tracking.md). The defaults are
/// placeholders until they are selected on the "select" split with a trained model
/// (TODO(#5): ROC evaluation with injected failures).
struct QualityOptions {
  /// Reference spreads of the quality: q = 1 / (1 + Σ_levels (σ_t/ref_t + σ_r/ref_r)).
  double reference_translation_spread_m = 0.01;
  double reference_rotation_spread_rad = 0.01;
  /// Failure when the level-3 hypothesis spread exceeds these (σ_t = sqrt(tr Σ_tt), m;
  /// σ_r = sqrt(tr Σ_rr), rad; Σ without the 0.1·I epsilon). <= 0 disables the rule.
  double max_translation_spread_m = 0.05;
  double max_rotation_spread_rad = 0.05;
  /// Failure when fewer than this fraction of the level-3 pixels receive a rendered keyframe
  /// colour (little overlap with the keyframe). <= 0 disables the rule.
  double min_rendered_fraction = 0.05;
  /// Failure when the estimate moved by more than this from the frame's guess (the networks are
  /// trained for small motions). <= 0 disables the rule.
  double max_frame_translation_m = 0.5;
  double max_frame_rotation_rad = 0.5;
};

/// Bits of TrackResult::failure_reasons.
enum FailureReason : uint32_t {
  kFailureNone = 0,
  kFailureNonFinite = 1u << 0,    ///< a hypothesis or the pose is NaN / inf
  kFailureSpread = 1u << 1,       ///< level-3 hypotheses disagree (σ_t or σ_r too large)
  kFailureLowOverlap = 1u << 2,   ///< too few rendered keyframe pixels at level 3
  kFailureLargeMotion = 1u << 3,  ///< estimate far from the guess
};

struct TrackerOptions {
  /// Frame size (the networks' 320×240); must be divisible by 4.
  int32_t width = geometry::kCanonicalWidth;
  int32_t height = geometry::kCanonicalHeight;
  /// Normalized intrinsics of every level (§2.3).
  geometry::NormalizedIntrinsics intrinsics = geometry::kCanonicalIntrinsics;
  /// Passes of the three-level stack per frame (§12.13: the reference driver ran 1).
  int32_t iterations = kDefaultPasses;
  /// Levels run per pass, coarse first (1..3). Fewer than 3 skips the finest levels (a coarse
  /// tracker: cheaper, less precise); models[levels..2] are then not read and may be empty.
  /// Quality, spread and overlap rules use the last level run.
  int32_t levels = kNumLevels;
  QualityOptions quality;
  /// Options of the three engines (ISA choice).
  EngineOptions engine;
};

/// One level of one track() call (the last pass when iterations > 1).
struct LevelResult {
  geometry::RelativePose guess;      ///< input keyframe → virtual camera
  geometry::RelativePose increment;  ///< mean δξ = (δr, δt), float32
  geometry::RelativePose result;     ///< compose_increment(guess, increment)
  /// Σ = (1/64) Σ_j (δξ_j − δξ)(δξ_j − δξ)ᵀ (order r, t), WITHOUT the 0.1·I epsilon.
  Matrix6d covariance = Matrix6d::Zero();
  double translation_spread_m = 0;  ///< sqrt(tr Σ_tt)
  double rotation_spread_rad = 0;   ///< sqrt(tr Σ_rr)
};

struct TrackResult {
  geometry::Se3 key_to_current;    ///< T_KC estimated
  geometry::Se3 world_to_current;  ///< T_C = T_KC ∘ T_K
  LevelResult levels[kNumLevels];  ///< index 0 = level 1 (coarse)
  /// Level-3 covariance (= levels[2].covariance), without the epsilon.
  Matrix6d covariance = Matrix6d::Zero();
  /// In (0, 1]: 1 / (1 + Σ_levels (σ_t/ref_t + σ_r/ref_r)) over the levels that ran; 0 when
  /// non-finite.
  double quality = 0;
  bool failed = false;
  uint32_t failure_reasons = kFailureNone;  ///< FailureReason bits
  /// Level-3 pixels whose near rendering (at the level-3 input guess) has a colour, and the
  /// keyframe's valid pixels (finite inverse depth > 0): the valid-pixel keyframe rule's inputs.
  int64_t rendered_pixels = 0;
  int64_t key_valid_pixels = 0;
};

/// The tracker of one camera. Not copyable or movable after init (engines point into it); not
/// thread safe. All memory lives in the caller's arena.
class Tracker {
 public:
  Tracker() = default;
  Tracker(const Tracker&) = delete;
  Tracker& operator=(const Tracker&) = delete;

  /// Arena bytes of init(models, kernels, ...) when the engines may use `isa` (pass
  /// kernels.runnable for this host, or a board's set). Pure. Validates the models first
  /// (kInvalidArgument with the reason in *err: wrong role / arch / level / resolution, wrong
  /// input or output shape or dtype, for the model at models[i], i = level − 1).
  static Status required_arena_bytes(const ModelView models[kNumLevels], const KernelTable& kernels,
                                     IsaSet isa, const TrackerOptions& options, size_t* bytes,
                                     ErrorInfo* err = nullptr);
  /// Arena bytes of init(estimator, ...) (no networks).
  static Status required_arena_bytes(const TrackerOptions& options, size_t* bytes,
                                     ErrorInfo* err = nullptr);

  /// Validates the three level models (models[0] = level 1 … models[2] = level 3; float32 or
  /// int8, with float32 or quantized graph inputs and outputs) and builds one Engine each over
  /// `arena`. The ModelViews are copied; their blobs and `kernels` must outlive the tracker.
  /// kInvalidArgument (message in last_error()) for a wrong model or options, kMisaligned for an
  /// arena not 64-byte aligned, kArenaTooSmall when smaller than required_arena_bytes().
  Status init(const ModelView models[kNumLevels], const KernelTable& kernels, ByteSpan arena,
              const TrackerOptions& options = {});
  /// As init() with `estimator` in place of the networks (tests, other pose estimators).
  /// `estimator` must outlive the tracker.
  Status init(MotionEstimator* estimator, ByteSpan arena, const TrackerOptions& options = {});

  /// Copies the keyframe into the arena: `image` (u8 H×W×3 or float 3×H×W in [−0.5, 0.5], of the
  /// options' size), inverse depth (H×W, m⁻¹; invalid = non-finite or <= 0) and its
  /// world-to-camera pose. kInvalidArgument for a wrong size or null pointer.
  Status set_keyframe(const geometry::ImageRef& image, const float* inverse_depth,
                      const geometry::Se3& world_to_key);

  /// Tracks `image` against the keyframe from the absolute guess `world_to_guess`: for each
  /// level 1..3 the keyframe is rendered at the current estimate, the estimator gives 64
  /// hypotheses, their mean is composed on the left (§4.6), and the result is the next level's
  /// guess. kInvalidArgument without a keyframe or for a wrong image; an engine or estimator
  /// error is passed on (message in last_error()). No heap allocation.
  Status track(const geometry::ImageRef& image, const geometry::Se3& world_to_guess,
               TrackResult* out);

  bool ready() const { return ready_; }
  bool has_keyframe() const { return has_keyframe_; }
  const geometry::Se3& keyframe_pose() const { return key_pose_; }
  int64_t keyframe_valid_pixels() const { return key_valid_pixels_; }
  const TrackerOptions& options() const { return options_; }
  const ErrorInfo& last_error() const { return error_; }
  /// The engine of level l (1..3); nullptr with an external estimator.
  const Engine* engine(int32_t level) const;

  /// Implementation detail: one level's network (engine and I/O buffers).
  struct NetLevel;
  struct Layout;

 private:
  Status init_common(ByteSpan arena, const Layout& layout);
  Status run_network(int32_t level_index, const LevelInputs& in, float* hypotheses);

  TrackerOptions options_;
  ModelView models_[kNumLevels];
  Engine engines_[kNumLevels];
  MotionEstimator* estimator_ = nullptr;
  const KernelTable* kernels_ = nullptr;
  uint8_t* arena_ = nullptr;
  size_t arena_bytes_ = 0;
  // Arena regions.
  float* key_image_ = nullptr;  ///< 3×H×W float
  float* key_depth_ = nullptr;  ///< H×W
  float* flow_f32_ = nullptr;   ///< level-3 sized [H,W,14]
  float* depth_f32_ = nullptr;  ///< level-3 sized [H,W,2]
  void* scratch_ = nullptr;
  size_t scratch_bytes_ = 0;
  void* qin_[2] = {nullptr, nullptr};  ///< quantized-input staging (int8 / u8 graph inputs)
  void* outputs_[kNumLevels][4] = {};  ///< graph output buffers
  int32_t motion_output_[kNumLevels] = {-1, -1, -1};
  int32_t flow_input_index_[kNumLevels] = {-1, -1, -1};
  geometry::Se3 key_pose_;
  int64_t key_valid_pixels_ = 0;
  bool has_keyframe_ = false;
  bool ready_ = false;
  ErrorInfo error_;
};

/// Mean and covariance of kNumHypotheses hypotheses (row j at h[6·j]): δξ = (1/64) Σ δξ_j
/// (float32 result of a float64 sum), Σ = (1/64) Σ (δξ_j − δξ)(δξ_j − δξ)ᵀ in float64 around the
/// float64 mean, without the epsilon. Pure.
void combine_hypotheses(const float* hypotheses, geometry::RelativePose* mean,
                        Matrix6d* covariance);

/// Checks that `model` is the tracking network of `level` for frames of width × height: metadata
/// role "tracking", arch "tracking<level>", level, resolution "<W_l>x<H_l>", inputs flow_input
/// [1,H_l,W_l,14] and depth_input [1,H_l,W_l,2] (f32, s8 or u8), output motion_predict
/// [1,64,1,6] (f32 or s8). kInvalidArgument with a message in *err.
Status validate_tracking_model(const ModelView& model, int32_t level, int32_t width, int32_t height,
                               ErrorInfo* err);

// ---------------------------------------------------------------------------------------------
// Keyframe policy (§6.4)

struct KeyframePolicyOptions {
  /// Rule 1: camera-centre distance ‖c_K − c‖ > this (m).
  double distance_threshold_m = 0.15;
  /// Rule 2: angle between the optical axes (third rows of R) > this (degrees; roll ignored).
  double angle_threshold_deg = 6.0;
  /// Rule 3 (the reference's broken valid-pixel rule, fixed): rendered_pixels <
  /// ratio · key_valid_pixels, counting PIXELS. The default 0.5/3 reproduces the reference's
  /// effective threshold (it compared non-zero values over 3 channels with 0.5). <= 0 disables.
  double valid_pixel_ratio = 0.5 / 3.0;
};

/// Which rule fired (first true rule in this order).
enum class KeyframeReason : uint8_t { kNone = 0, kDistance, kAngle, kValidPixels };
const char* keyframe_reason_name(KeyframeReason r);

class KeyframePolicy {
 public:
  KeyframePolicy() = default;
  explicit KeyframePolicy(const KeyframePolicyOptions& options) : options_(options) {}
  /// Rules 1-3 of §6.4 for the keyframe pose `key` and the tracked pose `current`
  /// (world-to-camera). Pure.
  KeyframeReason evaluate(const geometry::Se3& key, const geometry::Se3& current,
                          int64_t rendered_pixels, int64_t key_valid_pixels) const;
  /// ‖R_Kᵀt_K − R_Cᵀt_C‖ (m).
  static double centre_distance(const geometry::Se3& key, const geometry::Se3& current);
  /// degrees(acos(clamp(⟨R_K[2,:], R_C[2,:]⟩, 0, 1))).
  static double optical_axis_angle_deg(const geometry::Se3& key, const geometry::Se3& current);
  const KeyframePolicyOptions& options() const { return options_; }

 private:
  KeyframePolicyOptions options_;
};

// ---------------------------------------------------------------------------------------------
// Sequence tracking (§6.3, tracking-only mode: keyframe depth from the frame)

struct SequenceOptions {
  /// Pose of the first frame (the example uses ground truth so the trajectory is in its frame).
  geometry::Se3 init_pose;
  KeyframePolicyOptions policy;
};

struct FrameResult {
  geometry::Se3 world_to_camera;                  ///< the estimate appended to the trajectory
  bool initialised = false;                       ///< a keyframe exists after this frame
  bool tracked = false;                           ///< track() ran (false for the bootstrap frame)
  bool new_keyframe = false;                      ///< this frame became the keyframe
  KeyframeReason reason = KeyframeReason::kNone;  ///< the rule that fired (or kNone)
  /// A rule fired but the frame had no depth, so no keyframe was created.
  bool keyframe_skipped_no_depth = false;
  int32_t keyframes = 0;  ///< keyframes so far, this one included
  TrackResult track;      ///< valid when tracked
};

/// feed_frame of the reference driver over a Tracker (which it does not own).
class SequenceTracker {
 public:
  /// `tracker` must be initialised and outlive this object.
  Status init(Tracker* tracker, const SequenceOptions& options = {});
  /// §6.3: the first frame with depth becomes the keyframe at init_pose; every later frame is
  /// tracked with the previous estimate as guess, then the policy decides whether it becomes the
  /// keyframe (its estimated pose, `inverse_depth` as depth). `inverse_depth` may be nullptr (no
  /// depth for this frame). No heap allocation.
  Status feed_frame(const geometry::ImageRef& image, const float* inverse_depth, FrameResult* out);
  /// Forgets the trajectory; the next frame with depth bootstraps again.
  void reset();
  bool initialised() const { return initialised_; }
  int32_t keyframes() const { return keyframes_; }
  const geometry::Se3& last_pose() const { return last_pose_; }
  const KeyframePolicy& policy() const { return policy_; }

 private:
  Tracker* tracker_ = nullptr;
  SequenceOptions options_;
  KeyframePolicy policy_;
  geometry::Se3 last_pose_;
  int32_t keyframes_ = 0;
  bool initialised_ = false;
};

}  // namespace tracking
}  // namespace deeptam

#endif  // DEEPTAM_TRACKING_TRACKER_H_
