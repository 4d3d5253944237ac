// DeepTamSystem (docs/design.md §8.4). Arena layout (64-byte aligned): tracker | mapper |
// keyframe store (stored_keyframes × (u8 W·H·3 + float W·H)) | mapper output (cost-volume size) |
// bootstrap plane W·H | with a mapping runner: the queue of frames that arrive while it maps
// (mapper capacity × u8 W·H·3).
#include "deeptam/system/deeptam_system.h"
#include "lib/core/model_lookup.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace deeptam {
namespace system {
namespace {

using internal::arena_align_up;

constexpr size_t kAlign = 64;

Status check_options(const SystemOptions& o, ErrorInfo* err) {
  if (o.stored_keyframes < 1 || o.stored_keyframes > kMaxStoredKeyframes) {
    return err->set(Status::kInvalidArgument, "system: stored_keyframes %d outside 1..%d",
                    o.stored_keyframes, kMaxStoredKeyframes);
  }
  if (o.nb_iterations < 0 || o.nb_iterations > mapping::kMaxNarrowBandIterations) {
    return err->set(Status::kInvalidArgument, "system: nb_iterations %d outside 0..%d",
                    o.nb_iterations, mapping::kMaxNarrowBandIterations);
  }
  if (o.mapping_runner != nullptr && o.stored_keyframes < 2) {
    return err->set(Status::kInvalidArgument,
                    "system: background mapping needs stored_keyframes >= 2 (got %d): the active "
                    "keyframe stays while the next one is mapped",
                    o.stored_keyframes);
  }
  if (o.activate_after_frames < 0) {
    return err->set(Status::kInvalidArgument, "system: activate_after_frames %d is negative",
                    o.activate_after_frames);
  }
  if (!(o.bootstrap_plane_depth_m > 0) || o.bootstrap_frames < 1 || o.refine_every < 0) {
    return err->set(Status::kInvalidArgument,
                    "system: bootstrap_plane_depth_m must be > 0, bootstrap_frames >= 1, "
                    "refine_every >= 0");
  }
  return Status::kOk;
}

mapping::MapperOptions mapper_options(const SystemOptions& o) {
  mapping::MapperOptions m = o.mapper;
  m.cost_volume.width = o.tracker.width;
  m.cost_volume.height = o.tracker.height;
  m.intrinsics = o.tracker.intrinsics;
  return m;
}

}  // namespace

const char* system_state_name(SystemState s) {
  switch (s) {
    case SystemState::kUninitialised:
      return "uninitialised";
    case SystemState::kBootstrapping:
      return "bootstrapping";
    case SystemState::kTracking:
      return "tracking";
  }
  return "?";
}

const char* keyframe_depth_source_name(KeyframeDepthSource s) {
  switch (s) {
    case KeyframeDepthSource::kNone:
      return "none";
    case KeyframeDepthSource::kSensor:
      return "sensor";
    case KeyframeDepthSource::kBootstrapPlane:
      return "bootstrap_plane";
    case KeyframeDepthSource::kMapped:
      return "mapped";
  }
  return "?";
}

struct DeepTamSystem::Layout {
  size_t tracker_bytes = 0, mapper_bytes = 0;
  size_t store_off = 0, rgb_bytes = 0, depth_bytes = 0;
  size_t mapped_off = 0, plane_off = 0, queue_off = 0, total = 0;
};

namespace {

void layout_rest(const SystemOptions& o, DeepTamSystem::Layout* l) {
  const mapping::MapperOptions m = mapper_options(o);
  const size_t P = static_cast<size_t>(o.tracker.width) * static_cast<size_t>(o.tracker.height);
  const size_t Pm = static_cast<size_t>(m.cost_volume.cv_width()) *
                    static_cast<size_t>(m.cost_volume.cv_height());
  size_t c = arena_align_up(l->tracker_bytes) + arena_align_up(l->mapper_bytes);
  l->store_off = c;
  l->rgb_bytes = arena_align_up(3 * P);
  l->depth_bytes = arena_align_up(P * sizeof(float));
  c += (l->rgb_bytes + l->depth_bytes) * static_cast<size_t>(o.stored_keyframes);
  l->mapped_off = c;
  c += arena_align_up(Pm * sizeof(float));
  l->plane_off = c;
  c += arena_align_up(P * sizeof(float));
  l->queue_off = c;
  if (o.mapping_runner != nullptr) c += l->rgb_bytes * static_cast<size_t>(m.cost_volume.frames);
  l->total = c;
}

}  // namespace

Status DeepTamSystem::required_arena_bytes(const ModelView tracking_models[tracking::kNumLevels],
                                           const ModelView mapping_models[mapping::kMapperNets],
                                           const KernelTable& kernels, IsaSet isa,
                                           const SystemOptions& options, size_t* bytes,
                                           ErrorInfo* err) {
  ErrorInfo local;
  if (err == nullptr) err = &local;
  if (bytes == nullptr) return err->set(Status::kInvalidArgument, "system: null bytes");
  DEEPTAM_RETURN_IF_ERROR(check_options(options, err));
  Layout l;
  DEEPTAM_RETURN_IF_ERROR(tracking::Tracker::required_arena_bytes(
      tracking_models, kernels, isa, options.tracker, &l.tracker_bytes, err));
  DEEPTAM_RETURN_IF_ERROR(mapping::Mapper::required_arena_bytes(
      mapping_models, kernels, isa, mapper_options(options), &l.mapper_bytes, err));
  layout_rest(options, &l);
  *bytes = l.total;
  return Status::kOk;
}

Status DeepTamSystem::required_arena_bytes(const SystemOptions& options, size_t* bytes,
                                           ErrorInfo* err) {
  ErrorInfo local;
  if (err == nullptr) err = &local;
  if (bytes == nullptr) return err->set(Status::kInvalidArgument, "system: null bytes");
  DEEPTAM_RETURN_IF_ERROR(check_options(options, err));
  Layout l;
  DEEPTAM_RETURN_IF_ERROR(
      tracking::Tracker::required_arena_bytes(options.tracker, &l.tracker_bytes, err));
  DEEPTAM_RETURN_IF_ERROR(
      mapping::Mapper::required_arena_bytes(mapper_options(options), &l.mapper_bytes, err));
  layout_rest(options, &l);
  *bytes = l.total;
  return Status::kOk;
}

Status DeepTamSystem::init_store(ByteSpan arena, size_t offset, const Layout& l) {
  (void)offset;
  uint8_t* a = static_cast<uint8_t*>(arena.data);
  for (int32_t i = 0; i < kMaxStoredKeyframes; ++i) store_[i] = StoredKeyframe{};
  for (int32_t i = 0; i < options_.stored_keyframes; ++i) {
    const size_t off = l.store_off + static_cast<size_t>(i) * (l.rgb_bytes + l.depth_bytes);
    store_[i].rgb = a + off;
    store_[i].depth = reinterpret_cast<float*>(a + off + l.rgb_bytes);
  }
  mapped_ = reinterpret_cast<float*>(a + l.mapped_off);
  plane_ = reinterpret_cast<float*>(a + l.plane_off);
  queue_rgb_ = options_.mapping_runner != nullptr ? a + l.queue_off : nullptr;
  queue_stride_ = l.rgb_bytes;
  const size_t P =
      static_cast<size_t>(options_.tracker.width) * static_cast<size_t>(options_.tracker.height);
  const float inv = static_cast<float>(1.0 / options_.bootstrap_plane_depth_m);
  for (size_t p = 0; p < P; ++p) plane_[p] = inv;
  policy_ = tracking::KeyframePolicy(options_.policy);
  reset();
  ready_ = true;
  return Status::kOk;
}

namespace {
Status check_arena(ByteSpan arena, size_t total, ErrorInfo* err) {
  if (arena.data == nullptr || reinterpret_cast<uintptr_t>(arena.data) % kAlign != 0) {
    return err->set(Status::kMisaligned, "system: arena %p is not 64-byte aligned", arena.data);
  }
  if (arena.bytes < total) {
    return err->set(Status::kArenaTooSmall, "system: arena has %zu bytes, needs %zu (%zu missing)",
                    arena.bytes, total, total - arena.bytes);
  }
  return Status::kOk;
}
}  // namespace

Status DeepTamSystem::init(const ModelView tracking_models[tracking::kNumLevels],
                           const ModelView mapping_models[mapping::kMapperNets],
                           const KernelTable& kernels, ByteSpan arena,
                           const SystemOptions& options) {
  stop_background();
  ready_ = false;
  error_.clear();
  Layout l;
  DEEPTAM_RETURN_IF_ERROR(check_options(options, &error_));
  DEEPTAM_RETURN_IF_ERROR(tracking::Tracker::required_arena_bytes(
      tracking_models, kernels, kernels.runnable, options.tracker, &l.tracker_bytes, &error_));
  DEEPTAM_RETURN_IF_ERROR(
      mapping::Mapper::required_arena_bytes(mapping_models, kernels, kernels.runnable,
                                            mapper_options(options), &l.mapper_bytes, &error_));
  options_ = options;
  layout_rest(options_, &l);
  DEEPTAM_RETURN_IF_ERROR(check_arena(arena, l.total, &error_));
  uint8_t* a = static_cast<uint8_t*>(arena.data);
  Status s = tracker_.init(tracking_models, kernels, ByteSpan{a, arena_align_up(l.tracker_bytes)},
                           options.tracker);
  if (s != Status::kOk) return error_.set(s, "%s", tracker_.last_error().message());
  s = mapper_.init(mapping_models, kernels,
                   ByteSpan{a + arena_align_up(l.tracker_bytes), arena_align_up(l.mapper_bytes)},
                   mapper_options(options));
  if (s != Status::kOk) return error_.set(s, "%s", mapper_.last_error().message());
  return init_store(arena, 0, l);
}

Status DeepTamSystem::init(tracking::MotionEstimator* motion, mapping::DepthEstimator* depth,
                           ByteSpan arena, const SystemOptions& options) {
  stop_background();
  ready_ = false;
  error_.clear();
  Layout l;
  DEEPTAM_RETURN_IF_ERROR(check_options(options, &error_));
  DEEPTAM_RETURN_IF_ERROR(
      tracking::Tracker::required_arena_bytes(options.tracker, &l.tracker_bytes, &error_));
  DEEPTAM_RETURN_IF_ERROR(
      mapping::Mapper::required_arena_bytes(mapper_options(options), &l.mapper_bytes, &error_));
  options_ = options;
  layout_rest(options_, &l);
  DEEPTAM_RETURN_IF_ERROR(check_arena(arena, l.total, &error_));
  uint8_t* a = static_cast<uint8_t*>(arena.data);
  Status s = tracker_.init(motion, ByteSpan{a, arena_align_up(l.tracker_bytes)}, options.tracker);
  if (s != Status::kOk) return error_.set(s, "%s", tracker_.last_error().message());
  s = mapper_.init(depth,
                   ByteSpan{a + arena_align_up(l.tracker_bytes), arena_align_up(l.mapper_bytes)},
                   mapper_options(options));
  if (s != Status::kOk) return error_.set(s, "%s", mapper_.last_error().message());
  return init_store(arena, 0, l);
}

DeepTamSystem::~DeepTamSystem() { stop_background(); }

void DeepTamSystem::stop_background() {
  if (background_slot_ < 0) return;
  options_.mapping_runner->wait();
  background_slot_ = -1;
  queue_count_ = 0;
}

int32_t DeepTamSystem::mapping_keyframe() const {
  return background_slot_ >= 0 ? store_[background_slot_].id : -1;
}

void DeepTamSystem::reset() {
  stop_background();
  state_ = SystemState::kUninitialised;
  last_pose_ = options_.init_pose;
  frame_counter_ = 0;
  next_keyframe_id_ = 0;
  lost_count_ = 0;
  frames_since_keyframe_ = 0;
  active_ = -1;
  newest_ = -1;
  for (int32_t i = 0; i < options_.stored_keyframes; ++i) store_[i].id = -1;
  mapper_.clear();
}

const uint8_t* DeepTamSystem::keyframe_image() const {
  return active_ >= 0 ? store_[active_].rgb : nullptr;
}
const float* DeepTamSystem::keyframe_depth() const {
  return active_ >= 0 ? store_[active_].depth : nullptr;
}
const geometry::Se3& DeepTamSystem::keyframe_pose() const {
  return active_ >= 0 ? store_[active_].pose : options_.init_pose;
}
int32_t DeepTamSystem::keyframe_id() const { return active_ >= 0 ? store_[active_].id : -1; }
int64_t DeepTamSystem::keyframe_frame() const { return active_ >= 0 ? store_[active_].frame : -1; }
KeyframeDepthSource DeepTamSystem::keyframe_depth_source() const {
  return active_ >= 0 ? store_[active_].source : KeyframeDepthSource::kNone;
}

// ---------------------------------------------------------------------------------------------

Status DeepTamSystem::activate(int32_t slot) {
  const StoredKeyframe& k = store_[slot];
  const geometry::ImageRef im{k.rgb, geometry::ImageFormat::kRgbU8Hwc, options_.tracker.width,
                              options_.tracker.height};
  const Status s = tracker_.set_keyframe(im, k.depth, k.pose);
  if (s != Status::kOk) return error_.set(s, "%s", tracker_.last_error().message());
  active_ = slot;
  return Status::kOk;
}

Status DeepTamSystem::map_active_keyframe() {
  const Status s = mapper_.compute_depth(options_.nb_iterations, mapped_);
  if (s != Status::kOk) return error_.set(s, "%s", mapper_.last_error().message());
  return take_mapped(active_);
}

// The mapper's result becomes the depth of `slot`, which becomes active.
Status DeepTamSystem::take_mapped(int32_t slot) {
  StoredKeyframe& k = store_[slot];
  const int32_t W = options_.tracker.width, H = options_.tracker.height;
  const int32_t w = mapper_.depth_width(), h = mapper_.depth_height();
  if (w == W && h == H) {
    std::memcpy(k.depth, mapped_, static_cast<size_t>(W) * static_cast<size_t>(H) * sizeof(float));
  } else {
    // Half resolution: nearest 2× upsampling to the tracker's size.
    for (int32_t y = 0; y < H; ++y) {
      const int32_t sy = std::min(h - 1, y * h / H);
      for (int32_t x = 0; x < W; ++x) {
        const int32_t sx = std::min(w - 1, x * w / W);
        k.depth[static_cast<size_t>(y) * static_cast<size_t>(W) + static_cast<size_t>(x)] =
            mapped_[static_cast<size_t>(sy) * static_cast<size_t>(w) + static_cast<size_t>(sx)];
      }
    }
  }
  k.source = KeyframeDepthSource::kMapped;
  return activate(slot);
}

// ---- background mapping ---------------------------------------------------------------------
// While a task runs, it owns the mapper and mapped_; feed_frame() touches neither (frames go to
// the queue) until finish_background() has waited for it.

void DeepTamSystem::mapping_task(void* self) {
  DeepTamSystem* s = static_cast<DeepTamSystem*>(self);
  s->background_status_ = s->mapper_.compute_depth(s->options_.nb_iterations, s->mapped_);
}

void DeepTamSystem::start_background(int32_t slot, bool new_keyframe, SystemFrameResult* out) {
  background_slot_ = slot;
  background_new_ = new_keyframe;
  background_since_ = frame_counter_;
  background_status_ = Status::kOk;
  queue_head_ = 0;
  queue_count_ = 0;
  out->mapping_started = true;
  options_.mapping_runner->start(&DeepTamSystem::mapping_task, this);
}

// At the start of a frame: activates a background mapping that is due (activate_after_frames)
// or, with 0, one that has finished.
Status DeepTamSystem::poll_background(SystemFrameResult* out) {
  if (background_slot_ < 0) return Status::kOk;
  const int32_t after = options_.activate_after_frames;
  if (after > 0) {
    if (frame_counter_ - background_since_ < after) return Status::kOk;
    out->waited_for_mapping = !options_.mapping_runner->finished();
  } else if (!options_.mapping_runner->finished()) {
    return Status::kOk;
  }
  return finish_background(out);
}

// Waits for the background mapping, hands its frames to the mapper and activates its keyframe.
Status DeepTamSystem::finish_background(SystemFrameResult* out) {
  options_.mapping_runner->wait();
  const int32_t slot = background_slot_, queued = queue_count_;
  background_slot_ = -1;
  queue_count_ = 0;
  if (background_status_ != Status::kOk) {
    return error_.set(background_status_, "%s", mapper_.last_error().message());
  }
  const int32_t cap = mapper_.capacity();
  for (int32_t i = 0; i < queued; ++i) {
    const int32_t q = (queue_head_ + i) % cap;
    const Status s =
        mapper_.add_frame(queue_rgb_ + static_cast<size_t>(q) * queue_stride_, queue_pose_[q]);
    if (s != Status::kOk) return error_.set(s, "%s", mapper_.last_error().message());
  }
  DEEPTAM_RETURN_IF_ERROR(take_mapped(slot));
  out->keyframe_mapped = true;
  out->new_keyframe = background_new_;
  return Status::kOk;
}

// A tracked frame for the mapper: into its FIFO, or while a background mapping runs into the
// queue (a ring of the same capacity: the oldest ages out as it would in the FIFO).
Status DeepTamSystem::add_or_queue_frame(const uint8_t* rgb, const geometry::Se3& pose) {
  if (background_slot_ < 0) {
    const Status s = mapper_.add_frame(rgb, pose);
    if (s != Status::kOk) return error_.set(s, "%s", mapper_.last_error().message());
    return Status::kOk;
  }
  const int32_t cap = mapper_.capacity();
  int32_t q = 0;
  if (queue_count_ < cap) {
    q = (queue_head_ + queue_count_) % cap;
    ++queue_count_;
  } else {
    q = queue_head_;
    queue_head_ = (queue_head_ + 1) % cap;
  }
  const size_t P =
      static_cast<size_t>(options_.tracker.width) * static_cast<size_t>(options_.tracker.height);
  std::memcpy(queue_rgb_ + static_cast<size_t>(q) * queue_stride_, rgb, 3 * P);
  queue_pose_[q] = pose;
  return Status::kOk;
}

Status DeepTamSystem::new_keyframe(const uint8_t* rgb, const float* inverse_depth,
                                   const geometry::Se3& pose, SystemFrameResult* out) {
  int32_t slot = (newest_ + 1) % options_.stored_keyframes;
  // The active keyframe stays in use while a background mapping makes the next one.
  if (options_.mapping_runner != nullptr && slot == active_) {
    slot = (slot + 1) % options_.stored_keyframes;
  }
  StoredKeyframe& k = store_[slot];
  const size_t P =
      static_cast<size_t>(options_.tracker.width) * static_cast<size_t>(options_.tracker.height);
  std::memcpy(k.rgb, rgb, 3 * P);
  k.pose = pose;
  k.id = next_keyframe_id_++;
  k.frame = frame_counter_ - 1;
  newest_ = slot;
  frames_since_keyframe_ = 0;
  Status s = mapper_.set_keyframe(rgb, pose);  // the buffer stays (§8.1)
  if (s != Status::kOk) return error_.set(s, "%s", mapper_.last_error().message());
  const bool use_sensor = inverse_depth != nullptr && (state_ != SystemState::kTracking ||
                                                       options_.sensor_depth_for_all_keyframes);
  const bool map_now = !use_sensor && state_ == SystemState::kTracking && mapper_.num_frames() > 0;
  if (map_now && options_.mapping_runner != nullptr) {
    k.source = KeyframeDepthSource::kNone;
    start_background(slot, /*new_keyframe=*/true, out);
    return Status::kOk;
  }
  active_ = slot;
  out->new_keyframe = true;
  if (use_sensor) {
    std::memcpy(k.depth, inverse_depth, P * sizeof(float));
    k.source = KeyframeDepthSource::kSensor;
    return activate(slot);
  }
  if (map_now) {
    DEEPTAM_RETURN_IF_ERROR(map_active_keyframe());
    out->keyframe_mapped = true;
    return Status::kOk;
  }
  std::memcpy(k.depth, plane_, P * sizeof(float));
  k.source = KeyframeDepthSource::kBootstrapPlane;
  return activate(slot);
}

Status DeepTamSystem::start_bootstrap(const uint8_t* rgb, const float* inverse_depth,
                                      const geometry::Se3& pose, SystemFrameResult* out) {
  mapper_.clear();
  state_ = SystemState::kBootstrapping;
  last_pose_ = pose;
  DEEPTAM_RETURN_IF_ERROR(new_keyframe(rgb, inverse_depth, pose, out));
  if (store_[active_].source == KeyframeDepthSource::kSensor) state_ = SystemState::kTracking;
  return Status::kOk;
}

void DeepTamSystem::fill_result(SystemFrameResult* out) const {
  out->world_to_camera = last_pose_;
  out->state = state_;
  out->depth_source = keyframe_depth_source();
  out->keyframe_id = keyframe_id();
  out->keyframe_frame = keyframe_frame();
  out->keyframes = next_keyframe_id_;
  out->lost_count = lost_count_;
  out->mapper_frames = mapper_.num_frames();
  out->mapping_keyframe = mapping_keyframe();
}

Status DeepTamSystem::feed_frame(const uint8_t* rgb, const float* inverse_depth,
                                 SystemFrameResult* out) {
  if (!ready_) return error_.set(Status::kInvalidArgument, "system: not initialised");
  if (rgb == nullptr || out == nullptr) {
    return error_.set(Status::kInvalidArgument, "system: null image or result");
  }
  *out = SystemFrameResult{};
  ++frame_counter_;
  if (state_ == SystemState::kUninitialised) {
    DEEPTAM_RETURN_IF_ERROR(start_bootstrap(rgb, inverse_depth, options_.init_pose, out));
    fill_result(out);
    return Status::kOk;
  }
  DEEPTAM_RETURN_IF_ERROR(poll_background(out));
  const geometry::ImageRef im{rgb, geometry::ImageFormat::kRgbU8Hwc, options_.tracker.width,
                              options_.tracker.height};
  Status s = tracker_.track(im, last_pose_, &out->track);
  if (s != Status::kOk) return error_.set(s, "%s", tracker_.last_error().message());
  out->tracked = true;
  if (out->track.failed) {
    out->tracking_failed = true;
    bool recovered = false;
    const int32_t failed_slot = active_;
    // Re-tracking and a new bootstrap need the mapper: a background mapping finishes first (its
    // keyframe, the newest, is then the first tried).
    if (background_slot_ >= 0) DEEPTAM_RETURN_IF_ERROR(finish_background(out));
    if (options_.retrack_previous_keyframes && state_ == SystemState::kTracking) {
      const int32_t K = options_.stored_keyframes;
      for (int32_t i = 0; i < K && !recovered; ++i) {
        const int32_t slot = (newest_ - i + K) % K;
        if (slot == failed_slot || store_[slot].id < 0 ||
            store_[slot].source == KeyframeDepthSource::kBootstrapPlane) {
          continue;
        }
        DEEPTAM_RETURN_IF_ERROR(activate(slot));
        tracking::TrackResult r;
        s = tracker_.track(im, last_pose_, &r);
        if (s != Status::kOk) return error_.set(s, "%s", tracker_.last_error().message());
        if (!r.failed) {
          recovered = true;
          out->retracked = true;
          out->retracked_keyframe = store_[slot].id;
          out->track = r;
          // The mapper refines the keyframe tracking continues against.
          s = mapper_.set_keyframe(store_[slot].rgb, store_[slot].pose);
          if (s != Status::kOk) return error_.set(s, "%s", mapper_.last_error().message());
          frames_since_keyframe_ = 0;
        }
      }
      if (!recovered) DEEPTAM_RETURN_IF_ERROR(activate(failed_slot));
    }
    if (!recovered) {
      // Lost: a new bootstrap at this frame, at the last good pose (the trajectory continues
      // from there; its scale may differ from before).
      ++lost_count_;
      out->lost = true;
      DEEPTAM_RETURN_IF_ERROR(start_bootstrap(rgb, inverse_depth, last_pose_, out));
      fill_result(out);
      return Status::kOk;
    }
  }
  last_pose_ = out->track.world_to_current;
  if (state_ == SystemState::kBootstrapping) {
    DEEPTAM_RETURN_IF_ERROR(add_or_queue_frame(rgb, last_pose_));
    ++frames_since_keyframe_;
    double baseline = 0;
    for (int32_t i = 0; i < mapper_.num_frames(); ++i) {
      baseline = std::max(baseline, tracking::KeyframePolicy::centre_distance(
                                        mapper_.keyframe_pose(), mapper_.frame_pose(i)));
    }
    const bool enough = frames_since_keyframe_ >= options_.bootstrap_frames &&
                        baseline >= options_.bootstrap_min_baseline_m;
    if (enough || mapper_.num_frames() >= mapper_.capacity()) {
      DEEPTAM_RETURN_IF_ERROR(map_active_keyframe());
      state_ = SystemState::kTracking;
      out->keyframe_mapped = true;
      out->bootstrap_completed = true;
    }
    fill_result(out);
    return Status::kOk;
  }
  // While the next keyframe (or a refinement) is being mapped in the background: no keyframe
  // decision and no refinement until it is active.
  const bool mapping_in_flight = background_slot_ >= 0;
  const tracking::KeyframeReason reason =
      mapping_in_flight ? tracking::KeyframeReason::kNone
                        : policy_.evaluate(keyframe_pose(), last_pose_, out->track.rendered_pixels,
                                           out->track.key_valid_pixels);
  out->reason = reason;
  if (reason != tracking::KeyframeReason::kNone) {
    DEEPTAM_RETURN_IF_ERROR(new_keyframe(rgb, inverse_depth, last_pose_, out));
  } else {
    DEEPTAM_RETURN_IF_ERROR(add_or_queue_frame(rgb, last_pose_));
    ++frames_since_keyframe_;
    if (!mapping_in_flight && options_.refine_every > 0 &&
        frames_since_keyframe_ % options_.refine_every == 0 &&
        store_[active_].source != KeyframeDepthSource::kSensor) {
      if (options_.mapping_runner != nullptr) {
        start_background(active_, /*new_keyframe=*/false, out);
      } else {
        DEEPTAM_RETURN_IF_ERROR(map_active_keyframe());
        out->keyframe_mapped = true;
      }
    }
  }
  fill_result(out);
  return Status::kOk;
}

}  // namespace system
}  // namespace deeptam
