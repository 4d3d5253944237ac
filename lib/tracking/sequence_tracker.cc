// Sequence tracking (docs/design.md §6.3), tracking-only mode: keyframe depth comes with the
// frame (sensor depth). The mapping-based keyframe depth belongs to lib/system.
#include "deeptam/tracking/tracker.h"

namespace deeptam {
namespace tracking {

Status SequenceTracker::init(Tracker* tracker, const SequenceOptions& options) {
  if (tracker == nullptr || !tracker->ready()) return Status::kInvalidArgument;
  tracker_ = tracker;
  options_ = options;
  policy_ = KeyframePolicy(options.policy);
  reset();
  return Status::kOk;
}

void SequenceTracker::reset() {
  initialised_ = false;
  keyframes_ = 0;
  last_pose_ = options_.init_pose;
}

Status SequenceTracker::feed_frame(const geometry::ImageRef& image, const float* inverse_depth,
                                   FrameResult* out) {
  if (tracker_ == nullptr || out == nullptr) return Status::kInvalidArgument;
  out->tracked = false;
  out->new_keyframe = false;
  out->reason = KeyframeReason::kNone;
  out->keyframe_skipped_no_depth = false;
  if (!initialised_) {
    // Bootstrap: the trajectory restarts at init_pose until a frame with depth arrives.
    last_pose_ = options_.init_pose;
    out->world_to_camera = options_.init_pose;
    if (inverse_depth != nullptr) {
      DEEPTAM_RETURN_IF_ERROR(tracker_->set_keyframe(image, inverse_depth, options_.init_pose));
      initialised_ = true;
      keyframes_ = 1;
      out->new_keyframe = true;
    }
    out->initialised = initialised_;
    out->keyframes = keyframes_;
    return Status::kOk;
  }
  // Constant-position motion model: the previous estimate is the guess.
  DEEPTAM_RETURN_IF_ERROR(tracker_->track(image, last_pose_, &out->track));
  out->tracked = true;
  last_pose_ = out->track.world_to_current;
  out->world_to_camera = last_pose_;
  const KeyframeReason reason =
      policy_.evaluate(tracker_->keyframe_pose(), last_pose_, out->track.rendered_pixels,
                       out->track.key_valid_pixels);
  out->reason = reason;
  if (reason != KeyframeReason::kNone) {
    if (inverse_depth != nullptr) {
      DEEPTAM_RETURN_IF_ERROR(tracker_->set_keyframe(image, inverse_depth, last_pose_));
      ++keyframes_;
      out->new_keyframe = true;
    } else {
      out->keyframe_skipped_no_depth = true;
    }
  }
  out->initialised = true;
  out->keyframes = keyframes_;
  return Status::kOk;
}

}  // namespace tracking
}  // namespace deeptam
