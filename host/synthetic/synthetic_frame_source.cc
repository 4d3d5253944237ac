#include "host/synthetic/synthetic_frame_source.h"

namespace deeptam {
namespace capture {

Status SyntheticFrameSource::open(synthetic::SyntheticSource* source) {
  if (source == nullptr || source->intrinsics().width <= 0) {
    error_ = "synthetic source is null or not open";
    return Status::kInvalidArgument;
  }
  src_ = source;
  const synthetic::Intrinsics& k = source->intrinsics();
  info_ = SourceInfo();
  info_.calibration.fx = k.fx;
  info_.calibration.fy = k.fy;
  info_.calibration.cx = k.cx;
  info_.calibration.cy = k.cy;
  info_.calibration.width = k.width;
  info_.calibration.height = k.height;
  info_.calibration.depth_factor = synthetic::kTumDepthFactor;
  info_.has_depth = true;
  info_.has_ground_truth = true;
  info_.frame_count =
      static_cast<int64_t>(source->config().scenes) * static_cast<int64_t>(source->config().frames);
  depth_scratch_.resize(info_.depth_elements());
  error_.clear();
  return rewind();
}

Status SyntheticFrameSource::rewind() {
  scene_ = 0;
  index_ = 0;
  count_ = 0;
  return Status::kOk;
}

Status SyntheticFrameSource::next(Frame* frame) {
  if (src_ == nullptr) {
    error_ = "not open";
    return Status::kInvalidArgument;
  }
  if (count_ >= info_.frame_count) {
    frame->end_of_stream = true;
    return Status::kOk;
  }
  const Status buffers = check_frame_buffers(info_, *frame);
  if (buffers != Status::kOk) {
    error_ = buffers == Status::kMisaligned ? "frame buffers must be 64-byte aligned"
                                            : "frame buffers missing or too small";
    return buffers;
  }
  synthetic::Frame f;
  f.rgb = frame->rgb;
  f.depth = frame->depth_m != nullptr ? frame->depth_m : depth_scratch_.data();
  const Status s = src_->render(scene_, index_, &f);
  if (s != Status::kOk) {
    error_ =
        "render failed for scene " + std::to_string(scene_) + " frame " + std::to_string(index_);
    return s;
  }
  const size_t n = info_.depth_elements();
  if (frame->depth_u16 != nullptr) {
    synthetic::depth_to_u16(f.depth, n, synthetic::kTumDepthFactor, frame->depth_u16);
  }
  frame->end_of_stream = false;
  frame->index = count_;
  frame->timestamp = f.timestamp;
  frame->width = info_.calibration.width;
  frame->height = info_.calibration.height;
  frame->has_depth = frame->depth_u16 != nullptr || frame->depth_m != nullptr;
  frame->has_pose = true;
  frame->T_w2c = f.T_c2w.inverse();
  frame->calibration = info_.calibration;
  ++count_;
  if (++index_ >= src_->config().frames) {
    index_ = 0;
    ++scene_;
  }
  return Status::kOk;
}

}  // namespace capture
}  // namespace deeptam
