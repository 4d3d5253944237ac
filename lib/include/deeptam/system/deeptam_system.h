// DeepTamSystem: tracking and mapping together (docs/design.md §8.4).
// docs/mapping.md ("Full system") documents the bootstrap, the keyframe depth
// sources and the lost-tracking behaviour exactly.
//
//   deeptam::system::SystemOptions opt;                  // tracker, policy, mapper, bootstrap
//   size_t bytes = 0;
//   DEEPTAM_RETURN_IF_ERROR(deeptam::system::DeepTamSystem::required_arena_bytes(
//       tracking_models, mapping_models, kernels, kernels.runnable, opt, &bytes));
//   deeptam::system::DeepTamSystem sys;                  // one 64-byte aligned arena of `bytes`
//   DEEPTAM_RETURN_IF_ERROR(sys.init(tracking_models, mapping_models, kernels, {arena, bytes},
//   opt)); for each frame: sys.feed_frame(rgb, sensor_inverse_depth_or_null, &result);   // no heap
//
// Per frame: track against the active keyframe (guess: the previous estimate); buffer the frame
// in the mapper; on a keyframe-policy decision the frame becomes the keyframe and its depth is
// mapped from the buffered frames (§8.1: frames around it, the buffer is not cleared). Poses are
// world-to-camera. Images u8 W×H×3 at the tracker's size (canonically resampled, 320×240).
#ifndef DEEPTAM_SYSTEM_DEEPTAM_SYSTEM_H_
#define DEEPTAM_SYSTEM_DEEPTAM_SYSTEM_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/engine.h"
#include "deeptam/error.h"
#include "deeptam/geometry/se3.h"
#include "deeptam/kernel_abi.h"
#include "deeptam/mapping/mapper.h"
#include "deeptam/model.h"
#include "deeptam/status.h"
#include "deeptam/thread_pool.h"
#include "deeptam/tracking/tracker.h"

namespace deeptam {
namespace system {

/// Most keyframes kept for re-tracking (the active one included).
constexpr int32_t kMaxStoredKeyframes = 16;

struct SystemOptions {
  /// Frame size, intrinsics, quality thresholds, engine options of the tracker. The mapper's
  /// input size and intrinsics are taken from here.
  tracking::TrackerOptions tracker;
  tracking::KeyframePolicyOptions policy;
  /// Labels, resolution and FIFO capacity (cost_volume.frames) of the mapper, its engines.
  /// cost_volume.width/height are overwritten with the tracker's size.
  mapping::MapperOptions mapper;
  /// Narrow-band iterations per mapping (docs/mapping.md: 3 by default, the paper's
  /// convergence point).
  int32_t nb_iterations = mapping::kDefaultNarrowBandIterations;
  /// Pose of the first frame (e.g. ground truth, so the trajectory is in its frame).
  geometry::Se3 init_pose;

  // ---- bootstrap without sensor depth (small-motion assumption) ----
  /// The first keyframe's provisional depth while its first frames are tracked: a
  /// fronto-parallel plane at this distance (m).
  double bootstrap_plane_depth_m = 2.0;
  /// Bootstrap ends (the first keyframe is mapped with the FB + NB schedule) once this many
  /// frames were tracked against it and their largest camera-centre distance from it is at
  /// least bootstrap_min_baseline_m, or when the mapper's buffer is full.
  int32_t bootstrap_frames = 5;
  double bootstrap_min_baseline_m = 0.02;

  // ---- keyframe depth ----
  /// Every keyframe that arrives with sensor depth takes it (instead of mapping). Default: only
  /// the bootstrap keyframe uses sensor depth (docs/design.md §8.4); later keyframes are mapped.
  bool sensor_depth_for_all_keyframes = false;
  /// Re-map the active keyframe every this many buffered frames after its creation (its depth is
  /// refined as more frames arrive, §8.4); 0 = map once, at creation.
  int32_t refine_every = 0;

  // ---- lost tracking ----
  /// Previous keyframes kept (the active one included) for re-tracking, 1..kMaxStoredKeyframes.
  int32_t stored_keyframes = 4;
  /// Try re-tracking a failed frame against the stored keyframes (newest first) before
  /// declaring tracking lost.
  bool retrack_previous_keyframes = true;

  // ---- background mapping (docs/mapping.md "Full system", item 4) ----
  /// Null: a keyframe is mapped inside the feed_frame() that makes it (tracking waits for it).
  /// Set: after the bootstrap, new keyframes and refinements are mapped by this runner's task
  /// while feed_frame() goes on tracking against the previous keyframe; the mapped keyframe
  /// becomes active later (activate_after_frames). The mapper's engines should then have their
  /// own pool (MapperOptions::engine), not the tracker's: a pool runs one run() at a time. The
  /// runner must outlive the system; stored_keyframes must be >= 2.
  BackgroundRunner* mapping_runner = nullptr;
  /// With a runner, a keyframe mapped in the background becomes active at the feed_frame()
  /// this many frames after the one that made it, which waits for the mapping when it has not
  /// finished: the results depend on this count, never on timing (recorded sequences, tests).
  /// 0: at the first feed_frame() that finds the mapping finished; tracking never waits, and the
  /// results depend on timing (live cameras).
  int32_t activate_after_frames = 0;
};

/// What the system is doing.
enum class SystemState : uint8_t {
  kUninitialised = 0,  ///< no frame yet (or waiting for the first frame after reset)
  kBootstrapping,      ///< first keyframe without depth: tracking against a plane (small motion)
  kTracking,           ///< normal operation
};
const char* system_state_name(SystemState s);

/// Where a keyframe's depth came from.
enum class KeyframeDepthSource : uint8_t {
  kNone = 0,
  kSensor,          ///< the frame's sensor depth
  kBootstrapPlane,  ///< provisional plane of the small-motion bootstrap (not mapped yet)
  kMapped,          ///< the mapper (FB + NB iterations) from buffered frames
};
const char* keyframe_depth_source_name(KeyframeDepthSource s);

struct SystemFrameResult {
  geometry::Se3 world_to_camera;                    ///< the trajectory entry of this frame
  SystemState state = SystemState::kUninitialised;  ///< after this frame
  bool tracked = false;                             ///< track() ran against a keyframe
  bool tracking_failed = false;  ///< the tracker's failure flag on the active keyframe
  /// The failed frame was re-tracked successfully against a previous keyframe, which became
  /// active again.
  bool retracked = false;
  int32_t retracked_keyframe = -1;  ///< its keyframe id
  /// Tracking was lost (failed, re-tracking failed too): a new bootstrap started at this frame,
  /// at the last good pose. Always reported, never hidden.
  bool lost = false;
  bool new_keyframe = false;  ///< this frame became the active keyframe
  tracking::KeyframeReason reason = tracking::KeyframeReason::kNone;
  /// The active keyframe's depth was (re)computed by the mapper during this frame (bootstrap
  /// completion, new keyframe, or refinement).
  bool keyframe_mapped = false;
  bool bootstrap_completed = false;  ///< the bootstrap keyframe got its mapped depth now
  KeyframeDepthSource depth_source = KeyframeDepthSource::kNone;  ///< of the active keyframe
  int32_t keyframe_id = -1;     ///< id of the active keyframe (0, 1, ... in creation order)
  int64_t keyframe_frame = -1;  ///< its frame number (0-based count of feed_frame calls)
  int32_t keyframes = 0;        ///< keyframes created so far
  int32_t lost_count = 0;       ///< times tracking was lost so far
  int32_t mapper_frames = 0;    ///< frames in the mapper's buffer
  tracking::TrackResult track;  ///< valid when tracked (the active keyframe's attempt)

  // ---- background mapping ----
  /// A background mapping started at this frame (of keyframe mapping_keyframe: a new one, not
  /// active yet, or a refinement of the active one).
  bool mapping_started = false;
  /// Id of the keyframe being mapped in the background after this frame; -1 when none.
  int32_t mapping_keyframe = -1;
  /// This frame waited for a background mapping (activate_after_frames reached before it
  /// finished). keyframe_mapped (and new_keyframe for a new keyframe) report its activation.
  bool waited_for_mapping = false;
};

/// The full loop of one camera. Not copyable or movable after init; call it from one thread
/// (with a mapping runner, the system itself hands the mapper to the runner's thread and back).
/// Tracker, Mapper and the keyframe store live in the caller's arena; feed_frame() allocates
/// nothing.
class DeepTamSystem {
 public:
  DeepTamSystem() = default;
  /// Waits for a background mapping that is still running.
  ~DeepTamSystem();
  DeepTamSystem(const DeepTamSystem&) = delete;
  DeepTamSystem& operator=(const DeepTamSystem&) = delete;

  /// Arena bytes of init(): the tracker's, the mapper's and the keyframe store. Pure; validates
  /// the models and options (kInvalidArgument with the reason in *err).
  static Status required_arena_bytes(const ModelView tracking_models[tracking::kNumLevels],
                                     const ModelView mapping_models[mapping::kMapperNets],
                                     const KernelTable& kernels, IsaSet isa,
                                     const SystemOptions& options, size_t* bytes,
                                     ErrorInfo* err = nullptr);
  /// Arena bytes of init(motion, depth, ...) (seams in place of the networks).
  static Status required_arena_bytes(const SystemOptions& options, size_t* bytes,
                                     ErrorInfo* err = nullptr);

  /// Builds the tracker (3 level models) and the mapper (FB, NB, refine) over `arena`. Models,
  /// blobs and kernels must outlive the system. kInvalidArgument / kMisaligned /
  /// kArenaTooSmall with a message in last_error().
  Status init(const ModelView tracking_models[tracking::kNumLevels],
              const ModelView mapping_models[mapping::kMapperNets], const KernelTable& kernels,
              ByteSpan arena, const SystemOptions& options = {});
  /// As init() with a pose estimator and a depth estimator in place of the networks.
  Status init(tracking::MotionEstimator* motion, mapping::DepthEstimator* depth, ByteSpan arena,
              const SystemOptions& options = {});

  /// One frame: `rgb` u8 W×H×3; `inverse_depth` (W×H, m⁻¹, invalid = non-finite or <= 0) when
  /// the source has sensor depth, else nullptr. No heap allocation.
  Status feed_frame(const uint8_t* rgb, const float* inverse_depth, SystemFrameResult* out);
  /// Forgets everything (after waiting for a background mapping); the next frame bootstraps
  /// again at options.init_pose.
  void reset();
  /// Id of the keyframe a background mapping is working on; -1 when none.
  int32_t mapping_keyframe() const;

  bool ready() const { return ready_; }
  SystemState state() const { return state_; }
  int32_t keyframes() const { return next_keyframe_id_; }
  int64_t frames() const { return frame_counter_; }
  /// The active keyframe: image (u8 W×H×3), inverse depth (W×H), pose, id, frame number.
  const uint8_t* keyframe_image() const;
  const float* keyframe_depth() const;
  const geometry::Se3& keyframe_pose() const;
  int32_t keyframe_id() const;
  int64_t keyframe_frame() const;
  KeyframeDepthSource keyframe_depth_source() const;
  /// The mapper's last result at the cost-volume size (depth_width() × depth_height()); while a
  /// background mapping runs (mapping_keyframe() >= 0) it is being written.
  const float* mapped_depth() const { return mapped_; }
  int32_t mapped_width() const { return mapper_.depth_width(); }
  int32_t mapped_height() const { return mapper_.depth_height(); }
  const tracking::Tracker& tracker() const { return tracker_; }
  const mapping::Mapper& mapper() const { return mapper_; }
  const SystemOptions& options() const { return options_; }
  const ErrorInfo& last_error() const { return error_; }

  struct Layout;

 private:
  struct StoredKeyframe {
    uint8_t* rgb = nullptr;
    float* depth = nullptr;
    geometry::Se3 pose;
    int32_t id = -1;
    int64_t frame = -1;
    KeyframeDepthSource source = KeyframeDepthSource::kNone;
  };
  Status init_store(ByteSpan arena, size_t offset, const Layout& l);
  Status start_bootstrap(const uint8_t* rgb, const float* inverse_depth, const geometry::Se3& pose,
                         SystemFrameResult* out);
  Status new_keyframe(const uint8_t* rgb, const float* inverse_depth, const geometry::Se3& pose,
                      SystemFrameResult* out);
  Status map_active_keyframe();
  Status take_mapped(int32_t slot);
  Status activate(int32_t slot);
  void fill_result(SystemFrameResult* out) const;
  // Background mapping.
  static void mapping_task(void* self);
  void start_background(int32_t slot, bool new_keyframe, SystemFrameResult* out);
  Status poll_background(SystemFrameResult* out);
  Status finish_background(SystemFrameResult* out);
  Status add_or_queue_frame(const uint8_t* rgb, const geometry::Se3& pose);
  void stop_background();

  SystemOptions options_;
  tracking::Tracker tracker_;
  mapping::Mapper mapper_;
  tracking::KeyframePolicy policy_;
  StoredKeyframe store_[kMaxStoredKeyframes];
  int32_t active_ = -1;      ///< slot of the active keyframe
  int32_t newest_ = -1;      ///< slot of the newest keyframe
  float* mapped_ = nullptr;  ///< mapper output, cv size
  float* plane_ = nullptr;   ///< bootstrap plane, W×H
  SystemState state_ = SystemState::kUninitialised;
  geometry::Se3 last_pose_;
  int64_t frame_counter_ = 0;
  int32_t next_keyframe_id_ = 0;
  int32_t lost_count_ = 0;
  int32_t frames_since_keyframe_ = 0;
  // Background mapping: the slot being mapped (-1: none), whether it is a new keyframe, the
  // frame that started it, the task's status, and the frames that arrive meanwhile (a ring of
  // the mapper's capacity; they enter the mapper once the task has finished).
  int32_t background_slot_ = -1;
  bool background_new_ = false;
  int64_t background_since_ = 0;
  Status background_status_ = Status::kOk;
  uint8_t* queue_rgb_ = nullptr;
  size_t queue_stride_ = 0;
  geometry::Se3 queue_pose_[mapping::kMaxCostVolumeFrames];
  int32_t queue_head_ = 0, queue_count_ = 0;
  bool ready_ = false;
  ErrorInfo error_;
};

}  // namespace system
}  // namespace deeptam

#endif  // DEEPTAM_SYSTEM_DEEPTAM_SYSTEM_H_
