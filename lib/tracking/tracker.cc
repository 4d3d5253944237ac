// Tracker (docs/design.md §5.1 steps A-E, §5.4, §5.5, §6.2). Arena layout (64-byte aligned
// regions, in this order): engine 1 | engine 2 | engine 3 | key image 3·P floats | key inverse
// depth P | flow input 14·P | depth input 2·P | tracking-input scratch (level 3) | quantized
// input staging (only for s8/u8 graph inputs) | graph output buffers per level. P = W·H.
#include "deeptam/tracking/tracker.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "deeptam/geometry/image_ops.h"
#include "lib/core/model_lookup.h"

namespace deeptam {
namespace tracking {
namespace {

constexpr int32_t kMaxOutputs = 4;

using internal::arena_align_up;
using internal::dims_are;
using internal::graph_input_index;
using internal::tensor_bytes;

bool is_input_dtype(DType t) { return t == DType::kF32 || t == DType::kS8 || t == DType::kU8; }
bool is_output_dtype(DType t) { return t == DType::kF32 || t == DType::kS8; }

Status check_options(const TrackerOptions& o, ErrorInfo* err) {
  if (o.width < 4 || o.height < 4 || o.width % 4 != 0 || o.height % 4 != 0) {
    return err->set(Status::kInvalidArgument,
                    "tracker: frame size %dx%d is not a positive multiple of 4", o.width, o.height);
  }
  if (o.levels < 1 || o.levels > kNumLevels) {
    return err->set(Status::kInvalidArgument, "tracker: levels %d outside 1..%d", o.levels,
                    kNumLevels);
  }
  if (o.iterations < 1 || o.iterations > 16) {
    return err->set(Status::kInvalidArgument, "tracker: iterations %d outside 1..16", o.iterations);
  }
  if (!(o.intrinsics.fx > 0) || !(o.intrinsics.fy > 0)) {
    return err->set(Status::kInvalidArgument, "tracker: intrinsics fx, fy must be positive");
  }
  return Status::kOk;
}

// The graph output whose tensor name contains `name` (the graph builders call it
// "net_M<l>/motion/motion_predict"; the quantizer may append a suffix to its dequantized copy).
int32_t graph_output_index(const ModelView& m, const char* name) {
  return internal::graph_output_containing(m, name);
}

int32_t level_w(const TrackerOptions& o, int32_t level) { return o.width >> (3 - level); }
int32_t level_h(const TrackerOptions& o, int32_t level) { return o.height >> (3 - level); }

// Quantizes float NHWC values into an s8 / u8 graph input (per tensor, or per channel on axis 3).
void quantize_input(const float* x, size_t pixels, int32_t channels, const TensorView& v,
                    void* out) {
  const QuantParams& q = v.quant;
  const bool per_channel = q.count == channels && q.count > 1;
  const int32_t lo = v.dtype == DType::kU8 ? 0 : -128;
  const int32_t hi = v.dtype == DType::kU8 ? 255 : 127;
  for (size_t p = 0; p < pixels; ++p) {
    for (int32_t c = 0; c < channels; ++c) {
      const int32_t qi = per_channel ? c : 0;
      const float s = q.count > 0 ? q.scale[qi] : 1.0f;
      const int32_t zp = q.count > 0 ? q.zero_point[qi] : 0;
      const size_t i = p * static_cast<size_t>(channels) + static_cast<size_t>(c);
      float r = std::floor(x[i] / s + 0.5f);
      if (!(r == r)) r = 0.0f;  // NaN cannot occur (non-finite → 0 upstream); be safe
      const float fv = r + static_cast<float>(zp);
      int32_t qv;
      if (fv <= static_cast<float>(lo)) {
        qv = lo;
      } else if (fv >= static_cast<float>(hi)) {
        qv = hi;
      } else {
        qv = static_cast<int32_t>(fv);
      }
      if (v.dtype == DType::kU8) {
        static_cast<uint8_t*>(out)[i] = static_cast<uint8_t>(qv);
      } else {
        static_cast<int8_t*>(out)[i] = static_cast<int8_t>(qv);
      }
    }
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Model validation

Status validate_tracking_model(const ModelView& m, int32_t level, int32_t width, int32_t height,
                               ErrorInfo* err) {
  ErrorInfo local;
  if (err == nullptr) err = &local;
  if (level < 1 || level > kNumLevels) {
    return err->set(Status::kInvalidArgument, "tracker: level %d outside 1..3", level);
  }
  const int32_t w = width >> (3 - level), h = height >> (3 - level);
  const char* role = m.meta("role");
  const char* arch = m.meta("arch");
  if (role == nullptr || std::strcmp(role, "tracking") != 0) {
    return err->set(Status::kInvalidArgument,
                    "tracker: model for level %d has role '%s' (arch '%s'), expected a "
                    "'tracking' network",
                    level, role != nullptr ? role : "(none)", arch != nullptr ? arch : "(none)");
  }
  char want[32];
  std::snprintf(want, sizeof want, "tracking%d", static_cast<int>(level));
  if (arch == nullptr || std::strcmp(arch, want) != 0) {
    return err->set(Status::kInvalidArgument,
                    "tracker: model for level %d is arch '%s', expected '%s' (models[%d] must be "
                    "the level-%d network)",
                    level, arch != nullptr ? arch : "(none)", want, level - 1, level);
  }
  const char* lv = m.meta("level");
  char want_level[8];
  std::snprintf(want_level, sizeof want_level, "%d", static_cast<int>(level));
  if (lv == nullptr || std::strcmp(lv, want_level) != 0) {
    return err->set(Status::kInvalidArgument, "tracker: model for level %d has level '%s'", level,
                    lv != nullptr ? lv : "(none)");
  }
  const char* res = m.meta("resolution");
  char want_res[32];
  std::snprintf(want_res, sizeof want_res, "%dx%d", static_cast<int>(w), static_cast<int>(h));
  if (res == nullptr || std::strcmp(res, want_res) != 0) {
    return err->set(Status::kInvalidArgument,
                    "tracker: level-%d model has resolution '%s', expected '%s' for %dx%d frames",
                    level, res != nullptr ? res : "(none)", want_res, width, height);
  }
  if (m.num_inputs() != 2) {
    return err->set(Status::kInvalidArgument,
                    "tracker: level-%d model has %d graph inputs, expected 2 (flow_input, "
                    "depth_input)",
                    level, m.num_inputs());
  }
  const int32_t fi = graph_input_index(m, "flow_input");
  const int32_t di = graph_input_index(m, "depth_input");
  if (fi < 0 || di < 0) {
    return err->set(Status::kInvalidArgument, "tracker: level-%d model lacks graph input '%s'",
                    level, fi < 0 ? "flow_input" : "depth_input");
  }
  const TensorInfo ft = m.tensor(m.input(fi));
  const TensorInfo dt = m.tensor(m.input(di));
  if (!dims_are(ft, 1, h, w, 14) || !is_input_dtype(ft.dtype)) {
    return err->set(Status::kInvalidArgument,
                    "tracker: level-%d flow_input is %s [%d,%d,%d,%d] (rank %d), expected "
                    "[1,%d,%d,14] f32/s8/u8",
                    level, dtype_name(ft.dtype), ft.dims[0], ft.dims[1], ft.dims[2], ft.dims[3],
                    ft.rank, h, w);
  }
  if (!dims_are(dt, 1, h, w, 2) || !is_input_dtype(dt.dtype)) {
    return err->set(Status::kInvalidArgument,
                    "tracker: level-%d depth_input is %s [%d,%d,%d,%d] (rank %d), expected "
                    "[1,%d,%d,2] f32/s8/u8",
                    level, dtype_name(dt.dtype), dt.dims[0], dt.dims[1], dt.dims[2], dt.dims[3],
                    dt.rank, h, w);
  }
  const int32_t mo = graph_output_index(m, "motion_predict");
  if (mo < 0) {
    return err->set(Status::kInvalidArgument,
                    "tracker: level-%d model lacks graph output 'motion_predict'", level);
  }
  const TensorInfo mt = m.tensor(m.output(mo));
  if (!dims_are(mt, 1, kNumHypotheses, 1, 6) || !is_output_dtype(mt.dtype)) {
    return err->set(Status::kInvalidArgument,
                    "tracker: level-%d motion_predict is %s [%d,%d,%d,%d] (rank %d), expected "
                    "[1,64,1,6] f32/s8",
                    level, dtype_name(mt.dtype), mt.dims[0], mt.dims[1], mt.dims[2], mt.dims[3],
                    mt.rank);
  }
  if (m.num_outputs() > kMaxOutputs) {
    return err->set(Status::kInvalidArgument, "tracker: level-%d model has %d outputs (max %d)",
                    level, m.num_outputs(), kMaxOutputs);
  }
  return Status::kOk;
}

// ---------------------------------------------------------------------------------------------
// Layout

struct Tracker::Layout {
  size_t engine_off[kNumLevels] = {};
  size_t engine_bytes[kNumLevels] = {};
  size_t key_image_off = 0, key_depth_off = 0, flow_off = 0, depth_off = 0;
  size_t scratch_off = 0, scratch_bytes = 0;
  size_t qin_off[2] = {};
  size_t qin_bytes[2] = {};
  size_t out_off[kNumLevels][kMaxOutputs] = {};
  size_t out_bytes[kNumLevels][kMaxOutputs] = {};
  int32_t num_outputs[kNumLevels] = {};
  size_t total = 0;
};

namespace {

// Regions that do not depend on the networks.
void layout_common(const TrackerOptions& o, size_t* cursor, Tracker::Layout* l) {
  const size_t P = static_cast<size_t>(o.width) * static_cast<size_t>(o.height);
  size_t c = *cursor;
  l->key_image_off = c;
  c += arena_align_up(3 * P * sizeof(float));
  l->key_depth_off = c;
  c += arena_align_up(P * sizeof(float));
  l->flow_off = c;
  c += arena_align_up(14 * P * sizeof(float));
  l->depth_off = c;
  c += arena_align_up(2 * P * sizeof(float));
  l->scratch_off = c;
  l->scratch_bytes = geometry::tracking_input_scratch_bytes(o.width, o.height, kNumLevels);
  c += arena_align_up(l->scratch_bytes);
  *cursor = c;
}

Status layout_networks(const ModelView models[kNumLevels], const KernelTable& kernels, IsaSet isa,
                       const TrackerOptions& o, Tracker::Layout* l, ErrorInfo* err) {
  DEEPTAM_RETURN_IF_ERROR(check_options(o, err));
  size_t c = 0;
  for (int32_t i = 0; i < o.levels; ++i) {
    DEEPTAM_RETURN_IF_ERROR(validate_tracking_model(models[i], i + 1, o.width, o.height, err));
    ArenaRequirements req;
    ErrorInfo eerr;
    const Status s = required_arena_bytes(models[i], kernels, isa, o.engine, &req, &eerr);
    if (s != Status::kOk) {
      return err->set(s, "tracker: level-%d network cannot be planned: %s", i + 1, eerr.message());
    }
    l->engine_off[i] = c;
    l->engine_bytes[i] = req.total_bytes;
    c += arena_align_up(req.total_bytes);
  }
  layout_common(o, &c, l);
  for (int32_t i = 0; i < o.levels; ++i) {
    const ModelView& m = models[i];
    for (int32_t k = 0; k < 2; ++k) {
      const TensorInfo t =
          m.tensor(m.input(graph_input_index(m, k == 0 ? "flow_input" : "depth_input")));
      if (t.dtype != DType::kF32 && tensor_bytes(t) > l->qin_bytes[k]) {
        l->qin_bytes[k] = tensor_bytes(t);
      }
    }
  }
  for (int32_t k = 0; k < 2; ++k) {
    l->qin_off[k] = c;
    c += arena_align_up(l->qin_bytes[k]);
  }
  for (int32_t i = 0; i < o.levels; ++i) {
    const ModelView& m = models[i];
    l->num_outputs[i] = m.num_outputs();
    for (int32_t k = 0; k < m.num_outputs(); ++k) {
      l->out_off[i][k] = c;
      l->out_bytes[i][k] = tensor_bytes(m.tensor(m.output(k)));
      c += arena_align_up(l->out_bytes[i][k]);
    }
  }
  l->total = c;
  return Status::kOk;
}

Status layout_estimator(const TrackerOptions& o, Tracker::Layout* l, ErrorInfo* err) {
  DEEPTAM_RETURN_IF_ERROR(check_options(o, err));
  size_t c = 0;
  layout_common(o, &c, l);
  l->total = c;
  return Status::kOk;
}

}  // namespace

Status Tracker::required_arena_bytes(const ModelView models[kNumLevels], const KernelTable& kernels,
                                     IsaSet isa, const TrackerOptions& options, size_t* bytes,
                                     ErrorInfo* err) {
  ErrorInfo local;
  if (err == nullptr) err = &local;
  if (models == nullptr || bytes == nullptr) {
    return err->set(Status::kInvalidArgument, "tracker: null models or bytes");
  }
  Layout l;
  DEEPTAM_RETURN_IF_ERROR(layout_networks(models, kernels, isa, options, &l, err));
  *bytes = l.total;
  return Status::kOk;
}

Status Tracker::required_arena_bytes(const TrackerOptions& options, size_t* bytes, ErrorInfo* err) {
  ErrorInfo local;
  if (err == nullptr) err = &local;
  if (bytes == nullptr) return err->set(Status::kInvalidArgument, "tracker: null bytes");
  Layout l;
  DEEPTAM_RETURN_IF_ERROR(layout_estimator(options, &l, err));
  *bytes = l.total;
  return Status::kOk;
}

// ---------------------------------------------------------------------------------------------
// Init

Status Tracker::init_common(ByteSpan arena, const Layout& l) {
  DEEPTAM_RETURN_IF_ERROR(internal::check_arena(arena, l.total, "tracker", &error_));
  arena_ = static_cast<uint8_t*>(arena.data);
  arena_bytes_ = arena.bytes;
  key_image_ = reinterpret_cast<float*>(arena_ + l.key_image_off);
  key_depth_ = reinterpret_cast<float*>(arena_ + l.key_depth_off);
  flow_f32_ = reinterpret_cast<float*>(arena_ + l.flow_off);
  depth_f32_ = reinterpret_cast<float*>(arena_ + l.depth_off);
  scratch_ = arena_ + l.scratch_off;
  scratch_bytes_ = l.scratch_bytes;
  return Status::kOk;
}

Status Tracker::init(const ModelView models[kNumLevels], const KernelTable& kernels, ByteSpan arena,
                     const TrackerOptions& options) {
  ready_ = false;
  has_keyframe_ = false;
  error_.clear();
  if (models == nullptr) return error_.set(Status::kInvalidArgument, "tracker: null models");
  Layout l;
  DEEPTAM_RETURN_IF_ERROR(layout_networks(models, kernels, kernels.runnable, options, &l, &error_));
  options_ = options;
  DEEPTAM_RETURN_IF_ERROR(init_common(arena, l));
  estimator_ = nullptr;
  kernels_ = &kernels;
  for (int32_t k = 0; k < 2; ++k) qin_[k] = l.qin_bytes[k] > 0 ? arena_ + l.qin_off[k] : nullptr;
  for (int32_t i = 0; i < options.levels; ++i) {
    models_[i] = models[i];
    const Status s = engines_[i].init(
        models_[i], kernels, ByteSpan{arena_ + l.engine_off[i], arena_align_up(l.engine_bytes[i])},
        options.engine);
    if (s != Status::kOk) {
      return error_.set(s, "tracker: level-%d engine init failed: %s", i + 1,
                        engines_[i].last_error().message());
    }
    for (int32_t k = 0; k < kMaxOutputs; ++k) {
      outputs_[i][k] = k < l.num_outputs[i] ? arena_ + l.out_off[i][k] : nullptr;
    }
    motion_output_[i] = graph_output_index(models_[i], "motion_predict");
    flow_input_index_[i] = graph_input_index(models_[i], "flow_input");
  }
  ready_ = true;
  return Status::kOk;
}

Status Tracker::init(MotionEstimator* estimator, ByteSpan arena, const TrackerOptions& options) {
  ready_ = false;
  has_keyframe_ = false;
  error_.clear();
  if (estimator == nullptr) {
    return error_.set(Status::kInvalidArgument, "tracker: null estimator");
  }
  Layout l;
  DEEPTAM_RETURN_IF_ERROR(layout_estimator(options, &l, &error_));
  options_ = options;
  DEEPTAM_RETURN_IF_ERROR(init_common(arena, l));
  estimator_ = estimator;
  kernels_ = nullptr;
  ready_ = true;
  return Status::kOk;
}

const Engine* Tracker::engine(int32_t level) const {
  if (estimator_ != nullptr || !ready_ || level < 1 || level > options_.levels) return nullptr;
  return &engines_[level - 1];
}

// ---------------------------------------------------------------------------------------------
// Keyframe

Status Tracker::set_keyframe(const geometry::ImageRef& image, const float* inverse_depth,
                             const geometry::Se3& world_to_key) {
  if (!ready_) return error_.set(Status::kInvalidArgument, "tracker: not initialised");
  if (image.data == nullptr || inverse_depth == nullptr || image.width != options_.width ||
      image.height != options_.height) {
    return error_.set(Status::kInvalidArgument,
                      "tracker: keyframe must be a %dx%d image with inverse depth (got %dx%d%s)",
                      options_.width, options_.height, image.width, image.height,
                      inverse_depth == nullptr ? ", no depth" : "");
  }
  geometry::Se3 key_pose = world_to_key;
  const geometry::PoseError pose_error = geometry::sanitize_pose(&key_pose);
  if (pose_error != geometry::PoseError::kNone) {
    return error_.set(Status::kInvalidArgument, "tracker: keyframe pose rejected: %s",
                      geometry::pose_error_message(pose_error));
  }
  const size_t P = static_cast<size_t>(options_.width) * static_cast<size_t>(options_.height);
  if (image.format == geometry::ImageFormat::kRgbU8Hwc) {
    const uint8_t* rgb = static_cast<const uint8_t*>(image.data);
    for (size_t p = 0; p < P; ++p) {
      for (size_t c = 0; c < 3; ++c) key_image_[c * P + p] = geometry::u8_to_unit(rgb[3 * p + c]);
    }
  } else {
    std::memcpy(key_image_, image.data, 3 * P * sizeof(float));
  }
  std::memcpy(key_depth_, inverse_depth, P * sizeof(float));
  int64_t valid = 0;
  for (size_t p = 0; p < P; ++p) {
    if (std::isfinite(key_depth_[p]) && key_depth_[p] > 0.0f) ++valid;
  }
  key_valid_pixels_ = valid;
  key_pose_ = key_pose;
  has_keyframe_ = true;
  return Status::kOk;
}

// ---------------------------------------------------------------------------------------------
// Hypotheses

void combine_hypotheses(const float* h, geometry::RelativePose* mean, Matrix6d* covariance) {
  Vector6d m = Vector6d::Zero();
  for (int32_t j = 0; j < kNumHypotheses; ++j) {
    for (int32_t k = 0; k < 6; ++k) m[k] += static_cast<double>(h[6 * j + k]);
  }
  m /= static_cast<double>(kNumHypotheses);
  Matrix6d cov = Matrix6d::Zero();
  for (int32_t j = 0; j < kNumHypotheses; ++j) {
    Vector6d d;
    for (int32_t k = 0; k < 6; ++k) d[k] = static_cast<double>(h[6 * j + k]) - m[k];
    cov.noalias() += d * d.transpose();
  }
  cov /= static_cast<double>(kNumHypotheses);
  if (mean != nullptr) {
    for (int32_t k = 0; k < 3; ++k) {
      mean->r[k] = static_cast<float>(m[k]);
      mean->t[k] = static_cast<float>(m[3 + k]);
    }
  }
  if (covariance != nullptr) *covariance = cov;
}

// ---------------------------------------------------------------------------------------------
// Track

Status Tracker::run_network(int32_t li, const LevelInputs& in, float* hypotheses) {
  Engine& e = engines_[li];
  const size_t pixels = static_cast<size_t>(in.width) * static_cast<size_t>(in.height);
  ConstByteSpan inputs[2];
  const float* src[2] = {in.flow_input, in.depth_input};
  const int32_t channels[2] = {14, 2};
  const int32_t fi = flow_input_index_[li];
  for (int32_t k = 0; k < 2; ++k) {
    const int32_t gi = k == 0 ? fi : 1 - fi;
    const TensorView v = e.input_view(gi);
    const size_t bytes = e.input_bytes(gi);
    if (v.dtype == DType::kF32) {
      inputs[gi] = ConstByteSpan{src[k], bytes};
    } else {
      quantize_input(src[k], pixels, channels[k], v, qin_[k]);
      inputs[gi] = ConstByteSpan{qin_[k], bytes};
    }
  }
  ByteSpan outputs[kMaxOutputs];
  const int32_t n_out = models_[li].num_outputs();
  for (int32_t k = 0; k < n_out; ++k) {
    outputs[k] = ByteSpan{outputs_[li][k], e.output_bytes(k)};
  }
  const Status s = e.run(inputs, 2, outputs, n_out);
  if (s != Status::kOk) {
    return error_.set(s, "tracker: level-%d network failed at op %d: %s", li + 1, e.last_error_op(),
                      e.last_error().message());
  }
  const int32_t mo = motion_output_[li];
  const TensorView ov = e.output_view(mo);
  const int32_t n = kNumHypotheses * 6;
  if (ov.dtype == DType::kF32) {
    const float* o = static_cast<const float*>(outputs_[li][mo]);
    for (int32_t i = 0; i < n; ++i) hypotheses[i] = kMotionScale * o[i];
  } else {
    const int8_t* o = static_cast<const int8_t*>(outputs_[li][mo]);
    const float scale = ov.scale();
    const int32_t zp = ov.zero_point();
    for (int32_t i = 0; i < n; ++i) {
      hypotheses[i] = kMotionScale * (scale * static_cast<float>(static_cast<int32_t>(o[i]) - zp));
    }
  }
  return Status::kOk;
}

namespace {

// Quality and failure rule (docs/tracking.md) of a finished track: out holds the levels, the
// poses, the covariance and rendered_pixels; hyp the last level's hypotheses.
void judge_quality(const TrackerOptions& o, const geometry::Se3& guess, const float* hyp,
                   const geometry::RelativePose& rel, TrackResult* out) {
  const QualityOptions& q = o.quality;
  const LevelResult& last = out->levels[o.levels - 1];
  uint32_t reasons = kFailureNone;
  bool finite = out->covariance.allFinite() && rel.r.allFinite() && rel.t.allFinite() &&
                out->world_to_current.R.allFinite() && out->world_to_current.t.allFinite();
  for (int32_t i = 0; i < kNumHypotheses * 6 && finite; ++i) finite = std::isfinite(hyp[i]);
  if (!finite) reasons |= kFailureNonFinite;
  const double st = last.translation_spread_m, sr = last.rotation_spread_rad;
  if ((q.max_translation_spread_m > 0 && st > q.max_translation_spread_m) ||
      (q.max_rotation_spread_rad > 0 && sr > q.max_rotation_spread_rad)) {
    reasons |= kFailureSpread;
  }
  const double level3_pixels = static_cast<double>(o.width) * static_cast<double>(o.height);
  if (q.min_rendered_fraction > 0 &&
      static_cast<double>(out->rendered_pixels) < q.min_rendered_fraction * level3_pixels) {
    reasons |= kFailureLowOverlap;
  }
  if (finite) {
    const geometry::Se3 moved =
        geometry::relative_pose(guess, out->world_to_current);  // guess → estimate
    const double dt = moved.t.norm();
    const double dr = moved.angle_axis().norm();
    if ((q.max_frame_translation_m > 0 && dt > q.max_frame_translation_m) ||
        (q.max_frame_rotation_rad > 0 && dr > q.max_frame_rotation_rad)) {
      reasons |= kFailureLargeMotion;
    }
    // The spreads of every level that ran: the coarse levels' hypotheses react to a failure far
    // more than the last level's (docs/tracking.md, ROC).
    double normalized = 0;
    for (int32_t li = 0; li < o.levels; ++li) {
      const LevelResult& l = out->levels[li];
      if (q.reference_translation_spread_m > 0) {
        normalized += l.translation_spread_m / q.reference_translation_spread_m;
      }
      if (q.reference_rotation_spread_rad > 0) {
        normalized += l.rotation_spread_rad / q.reference_rotation_spread_rad;
      }
    }
    out->quality = 1.0 / (1.0 + normalized);
    if (!std::isfinite(out->quality)) out->quality = 0;
  } else {
    out->quality = 0;
  }
  out->failure_reasons = reasons;
  out->failed = reasons != kFailureNone;
}

}  // namespace

Status Tracker::track(const geometry::ImageRef& image, const geometry::Se3& world_to_guess,
                      TrackResult* out) {
  if (!ready_ || !has_keyframe_ || out == nullptr) {
    return error_.set(
        Status::kInvalidArgument, "tracker: %s",
        !ready_ ? "not initialised" : (!has_keyframe_ ? "no keyframe set" : "null result"));
  }
  if (image.data == nullptr || image.width != options_.width || image.height != options_.height) {
    return error_.set(Status::kInvalidArgument, "tracker: frame must be %dx%d (got %dx%d)",
                      options_.width, options_.height, image.width, image.height);
  }
  geometry::Se3 guess = world_to_guess;
  const geometry::PoseError pose_error = geometry::sanitize_pose(&guess);
  if (pose_error != geometry::PoseError::kNone) {
    return error_.set(Status::kInvalidArgument, "tracker: guess pose rejected: %s",
                      geometry::pose_error_message(pose_error));
  }
  const geometry::ImageRef key{key_image_, geometry::ImageFormat::kRgbF32Chw, options_.width,
                               options_.height};
  const geometry::RelativePose start =
      geometry::to_relative_pose(geometry::relative_pose(key_pose_, guess));
  geometry::RelativePose rel = start;
  float hyp[kNumHypotheses * 6];
  int64_t rendered = 0;
  for (int32_t pass = 0; pass < options_.iterations; ++pass) {
    for (int32_t li = 0; li < options_.levels; ++li) {
      const int32_t level = li + 1;
      LevelInputs in;
      in.level = level;
      in.width = level_w(options_, level);
      in.height = level_h(options_, level);
      in.flow_input = flow_f32_;
      in.depth_input = depth_f32_;
      in.guess = rel;
      // The engines' pool also builds the inputs (four tasks per level, the same bytes).
      ThreadPool* pool = options_.engine.threads > 1 ? options_.engine.pool : nullptr;
      Status s =
          geometry::build_tracking_input(key, key_depth_, image, options_.intrinsics, rel, level,
                                         flow_f32_, depth_f32_, scratch_, scratch_bytes_, pool);
      if (s != Status::kOk) {
        return error_.set(s, "tracker: level-%d input could not be built", level);
      }
      if (level == options_.levels) {
        // Valid-pixel rule input (§6.4 rule 3, fixed): pixels of the near rendering that
        // received a colour (holes are 0 in all three channels), counted at the last level and
        // scaled to the frame size when that level is coarser than the frame.
        const size_t P = static_cast<size_t>(in.width) * static_cast<size_t>(in.height);
        int64_t n = 0;
        for (size_t p = 0; p < P; ++p) {
          const float* px = flow_f32_ + 14 * p;
          if (px[0] != 0.0f || px[1] != 0.0f || px[2] != 0.0f) ++n;
        }
        const int64_t frame_pixels = static_cast<int64_t>(options_.width) * options_.height;
        rendered = n * (frame_pixels / static_cast<int64_t>(P));
      }
      if (estimator_ != nullptr) {
        s = estimator_->estimate(in, hyp);
        if (s != Status::kOk) {
          return error_.set(s, "tracker: level-%d motion estimator failed", level);
        }
      } else {
        DEEPTAM_RETURN_IF_ERROR(run_network(li, in, hyp));
      }
      LevelResult& lr = out->levels[li];
      lr.guess = rel;
      combine_hypotheses(hyp, &lr.increment, &lr.covariance);
      lr.result = geometry::compose_increment(rel, lr.increment);
      lr.rotation_spread_rad =
          std::sqrt(std::max(0.0, lr.covariance.topLeftCorner<3, 3>().trace()));
      lr.translation_spread_m =
          std::sqrt(std::max(0.0, lr.covariance.bottomRightCorner<3, 3>().trace()));
      rel = lr.result;
    }
  }
  out->key_to_current = geometry::from_relative_pose(rel);
  out->world_to_current = geometry::absolute_from_relative(key_pose_, out->key_to_current);
  // Levels not run pass the pose through unchanged.
  for (int32_t li = options_.levels; li < kNumLevels; ++li) {
    out->levels[li] = LevelResult{};
    out->levels[li].guess = rel;
    out->levels[li].result = rel;
  }
  out->covariance = out->levels[options_.levels - 1].covariance;
  out->rendered_pixels = rendered;
  out->key_valid_pixels = key_valid_pixels_;

  judge_quality(options_, guess, hyp, rel, out);
  return Status::kOk;
}

}  // namespace tracking
}  // namespace deeptam
