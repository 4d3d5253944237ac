// Mapper (docs/design.md §8.1, §8.2). Arena layout (64-byte aligned regions, in this order):
// engine FB | engine NB | engine refine | keyframe u8 W·H·3 | frame ring capacity·W·H·3 |
// keyframe at the cost-volume size (half resolution only) | keyframe float 3·P | C N·P and
// Z N·P (float consumers only) | cost-volume scratch (max of the paths used) | shared network
// input (max of fb_input / nb_input / refine_input) | d_prev | graph outputs per net | D, D_nb1 |
// host soft-argmin buffer (NB models without D_nb1). P = h·w at the cost-volume size.
#include "deeptam/mapping/mapper.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "deeptam/geometry/image_ops.h"
#include "lib/core/model_lookup.h"

namespace deeptam {
namespace mapping {
namespace {

constexpr int32_t kMaxOutputs = 4;

using internal::arena_align_up;
using internal::dims_are;
using internal::graph_input_index;
using internal::tensor_bytes;

const char* const kArch[kMapperNets] = {"mapping_fb", "mapping_nb", "mapping_refine"};
const char* const kInputName[kMapperNets] = {"fb_input", "nb_input", "refine_input"};

int32_t output_containing(const ModelView& m, const char* name) {
  return internal::graph_output_containing(m, name);
}

bool io_dtype(DType t) { return t == DType::kF32 || t == DType::kS8; }

// The output each net's pipeline reads: FB s (or r), NB D_nb1 (or -1: host soft-argmin from L),
// refine D_nb2.
int32_t primary_output(const ModelView& m, MapperNet net, int32_t labels, bool* fb_raw) {
  if (fb_raw != nullptr) *fb_raw = false;
  if (net == kMapperFb) {
    int32_t i = output_containing(m, "abs_tanh");
    if (i < 0) {
      i = output_containing(m, "refine1/conv2");
      if (i >= 0 && fb_raw != nullptr) *fb_raw = true;
    }
    return i;
  }
  if (net == kMapperNb) return output_containing(m, "soft_argmin");
  (void)labels;
  const int32_t i = output_containing(m, "predict_depth0");
  if (i >= 0) return i;
  return m.num_outputs() == 1 ? 0 : -1;
}

// The NB learned cost L: the first output of N channels that is not the soft-argmin.
int32_t nb_cost_output(const ModelView& m, int32_t labels) {
  for (int32_t i = 0; i < m.num_outputs(); ++i) {
    const TensorInfo t = m.tensor(m.output(i));
    if (std::strstr(t.name, "soft_argmin") == nullptr && t.rank == 4 && t.dims[3] == labels) {
      return i;
    }
  }
  return -1;
}

float dequantize(const TensorView& v, const void* data, size_t i) {
  if (v.dtype == DType::kF32) return static_cast<const float*>(data)[i];
  const int32_t q = static_cast<const int8_t*>(data)[i];
  return v.scale() * static_cast<float>(q - v.zero_point());
}

// floor(x/s + 0.5) + zp, clamped (the tracker's input rule), per tensor or per channel `channel`.
int8_t quantize_value(float x, const QuantParams& q, int32_t channel) {
  const int32_t qi = q.count > 1 ? channel : 0;
  const float s = q.count > 0 ? q.scale[qi] : 1.0f;
  const int32_t zp = q.count > 0 ? q.zero_point[qi] : 0;
  if (!std::isfinite(x)) x = 0.0f;
  const float fv = std::floor(x / s + 0.5f) + static_cast<float>(zp);
  if (!(fv > -128.0f)) return -128;
  if (fv >= 127.0f) return 127;
  return static_cast<int8_t>(fv);
}

float finite_or_zero(float v) { return std::isfinite(v) ? v : 0.0f; }

// The network input's rows below the cost volume (net_height() > cv_height(), half resolution
// at 320x240) hold real 0 in every channel: zero points for s8, 0.0f for f32 — what the SAME
// convolutions pad with anyway. `from` = cv pixels already written; v is the graph input view.
void pad_input_rows(const TensorView& v, void* data, size_t from) {
  const size_t total = static_cast<size_t>(v.h) * static_cast<size_t>(v.w);
  const size_t ch = static_cast<size_t>(v.c);
  if (from >= total) return;
  if (v.dtype == DType::kF32) {
    std::memset(static_cast<float*>(data) + from * ch, 0, (total - from) * ch * sizeof(float));
    return;
  }
  int8_t* o = static_cast<int8_t*>(data);
  for (size_t p = from; p < total; ++p) {
    for (size_t c = 0; c < ch; ++c) {
      const int32_t qi = v.quant.count > 1 ? static_cast<int32_t>(c) : 0;
      o[p * ch + c] = static_cast<int8_t>(v.quant.count > 0 ? v.quant.zero_point[qi] : 0);
    }
  }
}

Status check_options(const MapperOptions& o, ErrorInfo* err) {
  if (validate_cost_volume_config(o.cost_volume) != Status::kOk) {
    return err->set(Status::kInvalidArgument,
                    "mapper: invalid cost-volume configuration (labels %d, frames %d, %dx%d)",
                    o.cost_volume.labels, o.cost_volume.frames, o.cost_volume.width,
                    o.cost_volume.height);
  }
  if (!(o.intrinsics.fx > 0) || !(o.intrinsics.fy > 0)) {
    return err->set(Status::kInvalidArgument, "mapper: intrinsics fx, fy must be positive");
  }
  return Status::kOk;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Validation

Status validate_mapping_model(const ModelView& m, MapperNet net, const CostVolumeConfig& config,
                              ErrorInfo* err) {
  ErrorInfo local;
  if (err == nullptr) err = &local;
  if (net < kMapperFb || net > kMapperRefine) {
    return err->set(Status::kInvalidArgument, "mapper: net index %d outside 0..2",
                    static_cast<int>(net));
  }
  const char* want = kArch[net];
  const char* role = m.meta("role");
  const char* arch = m.meta("arch");
  if (role == nullptr || arch == nullptr || std::strcmp(role, want) != 0 ||
      std::strcmp(arch, want) != 0) {
    return err->set(Status::kInvalidArgument,
                    "mapper: nets[%d] has role '%s' arch '%s', expected '%s'",
                    static_cast<int>(net), role != nullptr ? role : "(none)",
                    arch != nullptr ? arch : "(none)", want);
  }
  const int32_t N = config.labels, w = config.net_width(), h = config.net_height();
  if (w != config.cv_width()) {
    return err->set(Status::kInvalidArgument,
                    "mapper: cost-volume width %d is not a multiple of %d (only the height is "
                    "padded for the networks)",
                    config.cv_width(), kMappingNetAlign);
  }
  char buf[48];
  std::snprintf(buf, sizeof buf, "%d", static_cast<int>(N));
  const char* labels = m.meta("labels");
  if (labels == nullptr || std::strcmp(labels, buf) != 0) {
    return err->set(Status::kInvalidArgument,
                    "mapper: %s model has labels '%s', the configuration has %d", want,
                    labels != nullptr ? labels : "(none)", static_cast<int>(N));
  }
  std::snprintf(buf, sizeof buf, "%dx%d", static_cast<int>(w), static_cast<int>(h));
  const char* res = m.meta("resolution");
  if (res == nullptr || std::strcmp(res, buf) != 0) {
    return err->set(Status::kInvalidArgument,
                    "mapper: %s model has resolution '%s', expected '%s' (the cost volume of "
                    "%dx%d input at %s resolution, height padded to a multiple of %d)",
                    want, res != nullptr ? res : "(none)", buf, config.width, config.height,
                    config.resolution == CostVolumeResolution::kHalf ? "half" : "full",
                    kMappingNetAlign);
  }
  const int32_t ii = graph_input_index(m, kInputName[net]);
  if (ii < 0) {
    return err->set(Status::kInvalidArgument, "mapper: %s model lacks graph input '%s'", want,
                    kInputName[net]);
  }
  const int32_t channels = (net == kMapperRefine ? 4 : 3) + N;
  const TensorInfo it = m.tensor(m.input(ii));
  if (!dims_are(it, 1, h, w, channels) || !io_dtype(it.dtype)) {
    return err->set(Status::kInvalidArgument,
                    "mapper: %s input %s is %s [%d,%d,%d,%d] (rank %d), expected [1,%d,%d,%d] "
                    "f32/s8",
                    want, kInputName[net], dtype_name(it.dtype), it.dims[0], it.dims[1], it.dims[2],
                    it.dims[3], it.rank, h, w, channels);
  }
  if (it.dtype == DType::kS8 && it.quant.count != 1 && it.quant.count != channels) {
    return err->set(Status::kInvalidArgument,
                    "mapper: %s input %s has %d quantization entries (1 or %d)", want,
                    kInputName[net], it.quant.count, channels);
  }
  int32_t expected_inputs = 1;
  if (net == kMapperNb) {
    const int32_t di = graph_input_index(m, "d_prev");
    if (di >= 0) {
      const TensorInfo dt = m.tensor(m.input(di));
      if (!dims_are(dt, 1, h, w, 1) || !io_dtype(dt.dtype)) {
        return err->set(Status::kInvalidArgument,
                        "mapper: mapping_nb d_prev is %s [%d,%d,%d,%d], expected [1,%d,%d,1]",
                        dtype_name(dt.dtype), dt.dims[0], dt.dims[1], dt.dims[2], dt.dims[3], h, w);
      }
      expected_inputs = 2;
    }
  }
  if (m.num_inputs() != expected_inputs) {
    return err->set(Status::kInvalidArgument,
                    "mapper: %s model has %d graph inputs, expected %d (a graph built with "
                    "include_unused is not supported)",
                    want, m.num_inputs(), expected_inputs);
  }
  if (m.num_outputs() > kMaxOutputs) {
    return err->set(Status::kInvalidArgument, "mapper: %s model has %d outputs (max %d)", want,
                    m.num_outputs(), kMaxOutputs);
  }
  const int32_t po = primary_output(m, net, N, nullptr);
  if (net == kMapperNb) {
    if (nb_cost_output(m, N) < 0) {
      return err->set(Status::kInvalidArgument,
                      "mapper: mapping_nb model has no learned-cost output of %d channels", N);
    }
    if ((po >= 0) != (expected_inputs == 2)) {
      return err->set(Status::kInvalidArgument,
                      "mapper: mapping_nb model has %s d_prev input but %s soft_argmin output",
                      expected_inputs == 2 ? "a" : "no", po >= 0 ? "a" : "no");
    }
  } else if (po < 0) {
    return err->set(Status::kInvalidArgument, "mapper: %s model lacks its depth output (%s)", want,
                    net == kMapperFb ? "abs_tanh or refine1/conv2" : "predict_depth0");
  }
  for (int32_t k = 0; k < m.num_outputs(); ++k) {
    const TensorInfo t = m.tensor(m.output(k));
    if (!io_dtype(t.dtype)) {
      return err->set(Status::kInvalidArgument, "mapper: %s output %s is %s (f32/s8 expected)",
                      want, t.name, dtype_name(t.dtype));
    }
  }
  if (po >= 0 && !dims_are(m.tensor(m.output(po)), 1, h, w, 1)) {
    return err->set(Status::kInvalidArgument, "mapper: %s depth output is not [1,%d,%d,1]", want, h,
                    w);
  }
  return Status::kOk;
}

// ---------------------------------------------------------------------------------------------
// Layout

struct Mapper::Layout {
  size_t engine_off[kMapperNets] = {};
  size_t engine_bytes[kMapperNets] = {};
  size_t key_rgb_off = 0, frames_off = 0, key_small_off = 0, key_f32_off = 0;
  size_t cost_off = 0, labels_off = 0;
  bool has_f32 = false, has_small = false, has_tmp = false;
  size_t scratch_off = 0, scratch_bytes = 0;
  size_t input_off = 0, input_bytes = 0;
  size_t dprev_off = 0, dprev_bytes = 0;
  size_t out_off[kMapperNets][kMaxOutputs] = {};
  int32_t num_outputs[kMapperNets] = {};
  size_t depth_off = 0, dnb1_off = 0, tmp_off = 0;
  size_t total = 0;
};

namespace {

// needs_f32: some consumer uses float costs; needs_s8: some input is s8.
void layout_buffers(const MapperOptions& o, bool needs_f32, bool needs_s8, bool needs_tmp,
                    size_t* cursor, Mapper::Layout* l) {
  const CostVolumeConfig& c = o.cost_volume;
  const size_t in_px = static_cast<size_t>(c.width) * static_cast<size_t>(c.height);
  const size_t P = static_cast<size_t>(c.cv_width()) * static_cast<size_t>(c.cv_height());
  const size_t N = static_cast<size_t>(c.labels);
  size_t p = *cursor;
  l->key_rgb_off = p;
  p += arena_align_up(in_px * 3);
  l->frames_off = p;
  p += arena_align_up(in_px * 3) * static_cast<size_t>(c.frames);
  l->has_small = c.resolution == CostVolumeResolution::kHalf;
  l->key_small_off = p;
  if (l->has_small) p += arena_align_up(P * 3);
  l->key_f32_off = p;
  p += arena_align_up(3 * P * sizeof(float));
  l->has_f32 = needs_f32;
  l->cost_off = p;
  l->labels_off = p;
  if (needs_f32) {
    p += arena_align_up(N * P * sizeof(float));
    l->labels_off = p;
    p += arena_align_up(N * P * sizeof(float));
  }
  size_t scratch = 0;
  CostVolumeConfig fb = c, nb = c;
  fb.band = CostVolumeBand::kFixed;
  nb.band = CostVolumeBand::kNarrow;
  if (needs_f32) {
    scratch = std::max(scratch, cost_volume_f32_scratch_bytes(fb));
    scratch = std::max(scratch, cost_volume_f32_scratch_bytes(nb));
  }
  if (needs_s8) {
    // The networks' thread count splits the cost volumes too (per-worker rows in the scratch).
    scratch = std::max(scratch, cost_volume_scratch_bytes(fb, o.engine.threads));
    scratch = std::max(scratch, cost_volume_scratch_bytes(nb, o.engine.threads));
  }
  l->scratch_off = p;
  l->scratch_bytes = scratch;
  p += arena_align_up(scratch);
  l->input_off = p;
  p += arena_align_up(l->input_bytes);
  l->dprev_off = p;
  p += arena_align_up(l->dprev_bytes);
  for (int32_t n = 0; n < kMapperNets; ++n) {
    for (int32_t k = 0; k < l->num_outputs[n]; ++k) {
      const size_t b = l->out_off[n][k];  // holds the byte count until placed
      l->out_off[n][k] = p;
      p += arena_align_up(b);
    }
  }
  l->depth_off = p;
  p += arena_align_up(P * sizeof(float));
  l->dnb1_off = p;
  p += arena_align_up(P * sizeof(float));
  l->has_tmp = needs_tmp;
  l->tmp_off = p;
  if (needs_tmp) p += arena_align_up(N * P * sizeof(float));
  *cursor = p;
}

Status layout_networks(const ModelView nets[kMapperNets], const KernelTable& kernels, IsaSet isa,
                       const MapperOptions& o, Mapper::Layout* l, ErrorInfo* err) {
  DEEPTAM_RETURN_IF_ERROR(check_options(o, err));
  size_t c = 0;
  bool needs_f32 = false, needs_s8 = false, needs_tmp = false;
  const int32_t num_nets = o.fixed_band_only ? 1 : kMapperNets;
  for (int32_t i = 0; i < num_nets; ++i) {
    const MapperNet net = static_cast<MapperNet>(i);
    DEEPTAM_RETURN_IF_ERROR(validate_mapping_model(nets[i], net, o.cost_volume, err));
    ArenaRequirements req;
    ErrorInfo eerr;
    const Status s = required_arena_bytes(nets[i], kernels, isa, o.engine, &req, &eerr);
    if (s != Status::kOk) {
      return err->set(s, "mapper: %s network cannot be planned: %s", kArch[i], eerr.message());
    }
    l->engine_off[i] = c;
    l->engine_bytes[i] = req.total_bytes;
    c += arena_align_up(req.total_bytes);
    const ModelView& m = nets[i];
    const TensorInfo it = m.tensor(m.input(graph_input_index(m, kInputName[i])));
    if (it.dtype == DType::kS8) {
      needs_s8 = true;
    } else {
      needs_f32 = true;
    }
    l->input_bytes = std::max(l->input_bytes, tensor_bytes(it));
    if (net == kMapperNb) {
      const int32_t di = graph_input_index(m, "d_prev");
      if (di >= 0) {
        l->dprev_bytes = tensor_bytes(m.tensor(m.input(di)));
      } else {
        needs_tmp = true;
      }
    }
    l->num_outputs[i] = m.num_outputs();
    for (int32_t k = 0; k < m.num_outputs(); ++k) {
      l->out_off[i][k] = tensor_bytes(m.tensor(m.output(k)));
    }
  }
  layout_buffers(o, needs_f32, needs_s8, needs_tmp, &c, l);
  l->total = c;
  return Status::kOk;
}

Status layout_estimator(const MapperOptions& o, Mapper::Layout* l, ErrorInfo* err) {
  DEEPTAM_RETURN_IF_ERROR(check_options(o, err));
  size_t c = 0;
  layout_buffers(o, true, false, false, &c, l);
  l->total = c;
  return Status::kOk;
}

}  // namespace

Status Mapper::required_arena_bytes(const ModelView nets[kMapperNets], const KernelTable& kernels,
                                    IsaSet isa, const MapperOptions& options, size_t* bytes,
                                    ErrorInfo* err) {
  ErrorInfo local;
  if (err == nullptr) err = &local;
  if (nets == nullptr || bytes == nullptr) {
    return err->set(Status::kInvalidArgument, "mapper: null nets or bytes");
  }
  Layout l;
  DEEPTAM_RETURN_IF_ERROR(layout_networks(nets, kernels, isa, options, &l, err));
  *bytes = l.total;
  return Status::kOk;
}

Status Mapper::required_arena_bytes(const MapperOptions& options, size_t* bytes, ErrorInfo* err) {
  ErrorInfo local;
  if (err == nullptr) err = &local;
  if (bytes == nullptr) return err->set(Status::kInvalidArgument, "mapper: null bytes");
  Layout l;
  DEEPTAM_RETURN_IF_ERROR(layout_estimator(options, &l, err));
  *bytes = l.total;
  return Status::kOk;
}

// ---------------------------------------------------------------------------------------------
// Init

Status Mapper::init_common(ByteSpan arena, const Layout& l) {
  DEEPTAM_RETURN_IF_ERROR(internal::check_arena(arena, l.total, "mapper", &error_));
  arena_ = static_cast<uint8_t*>(arena.data);
  key_rgb_ = arena_ + l.key_rgb_off;
  frames_rgb_ = arena_ + l.frames_off;
  key_small_ = l.has_small ? arena_ + l.key_small_off : nullptr;
  key_f32_ = reinterpret_cast<float*>(arena_ + l.key_f32_off);
  cost_f32_ = l.has_f32 ? reinterpret_cast<float*>(arena_ + l.cost_off) : nullptr;
  labels_f32_ = l.has_f32 ? reinterpret_cast<float*>(arena_ + l.labels_off) : nullptr;
  cv_scratch_ = l.scratch_bytes > 0 ? arena_ + l.scratch_off : nullptr;
  cv_scratch_bytes_ = l.scratch_bytes;
  net_input_ = l.input_bytes > 0 ? arena_ + l.input_off : nullptr;
  dprev_input_ = l.dprev_bytes > 0 ? arena_ + l.dprev_off : nullptr;
  for (int32_t n = 0; n < kMapperNets; ++n) {
    for (int32_t k = 0; k < kMaxOutputs; ++k) {
      outputs_[n][k] = k < l.num_outputs[n] ? arena_ + l.out_off[n][k] : nullptr;
    }
  }
  depth_ = reinterpret_cast<float*>(arena_ + l.depth_off);
  d_nb1_ = reinterpret_cast<float*>(arena_ + l.dnb1_off);
  tmp_f32_ = l.has_tmp ? reinterpret_cast<float*>(arena_ + l.tmp_off) : nullptr;
  clear();
  return Status::kOk;
}

Status Mapper::init(const ModelView nets[kMapperNets], const KernelTable& kernels, ByteSpan arena,
                    const MapperOptions& options) {
  ready_ = false;
  error_.clear();
  if (nets == nullptr) return error_.set(Status::kInvalidArgument, "mapper: null nets");
  Layout l;
  DEEPTAM_RETURN_IF_ERROR(layout_networks(nets, kernels, kernels.runnable, options, &l, &error_));
  options_ = options;
  DEEPTAM_RETURN_IF_ERROR(init_common(arena, l));
  estimator_ = nullptr;
  const int32_t N = options.cost_volume.labels;
  const int32_t num_nets = options.fixed_band_only ? 1 : kMapperNets;
  for (int32_t i = num_nets; i < kMapperNets; ++i) models_[i] = ModelView{};
  for (int32_t i = 0; i < num_nets; ++i) {
    models_[i] = nets[i];
    const Status s = engines_[i].init(
        models_[i], kernels, ByteSpan{arena_ + l.engine_off[i], arena_align_up(l.engine_bytes[i])},
        options.engine);
    if (s != Status::kOk) {
      return error_.set(s, "mapper: %s engine init failed: %s", kArch[i],
                        engines_[i].last_error().message());
    }
    in_index_[i] = graph_input_index(models_[i], kInputName[i]);
    const TensorView v = engines_[i].input_view(in_index_[i]);
    s8_input_[i] = v.dtype == DType::kS8;
    if (s8_input_[i]) {
      const bool refine = i == kMapperRefine;
      const Status q =
          cost_volume_prepare_s8(options.cost_volume, v.quant, v.c, refine ? 4 : 3, true, &cvq_[i]);
      if (q != Status::kOk) {
        return error_.set(q, "mapper: %s input quantization unusable for the cost volume",
                          kArch[i]);
      }
      cost_volume_select_kernel(kernels, options.engine, &cvq_[i]);
    }
    out_index_[i] = primary_output(models_[i], static_cast<MapperNet>(i), N, nullptr);
  }
  dprev_index_ = options.fixed_band_only ? -1 : graph_input_index(models_[kMapperNb], "d_prev");
  nb_cost_output_ = options.fixed_band_only ? -1 : nb_cost_output(models_[kMapperNb], N);
  ready_ = true;
  return Status::kOk;
}

Status Mapper::init(DepthEstimator* estimator, ByteSpan arena, const MapperOptions& options) {
  ready_ = false;
  error_.clear();
  if (estimator == nullptr) return error_.set(Status::kInvalidArgument, "mapper: null estimator");
  Layout l;
  DEEPTAM_RETURN_IF_ERROR(layout_estimator(options, &l, &error_));
  options_ = options;
  DEEPTAM_RETURN_IF_ERROR(init_common(arena, l));
  estimator_ = estimator;
  ready_ = true;
  return Status::kOk;
}

const Engine* Mapper::engine(int32_t net) const {
  if (estimator_ != nullptr || !ready_ || net < 0 || net >= kMapperNets) return nullptr;
  if (options_.fixed_band_only && net != kMapperFb) return nullptr;
  return &engines_[net];
}

// ---------------------------------------------------------------------------------------------
// State

void Mapper::clear() {
  head_ = 0;
  count_ = 0;
  has_keyframe_ = false;
}

Status Mapper::set_keyframe(const uint8_t* rgb, const geometry::Se3& world_to_key) {
  if (!ready_) return error_.set(Status::kInvalidArgument, "mapper: not initialised");
  if (rgb == nullptr) return error_.set(Status::kInvalidArgument, "mapper: null keyframe image");
  const CostVolumeConfig& c = options_.cost_volume;
  const size_t bytes = static_cast<size_t>(c.width) * static_cast<size_t>(c.height) * 3;
  std::memcpy(key_rgb_, rgb, bytes);
  key_pose_ = world_to_key;
  // The keyframe at the cost-volume size (the networks' RGB channels), float [−0.5, 0.5].
  const uint8_t* small = key_rgb_;
  if (key_small_ != nullptr) {
    DEEPTAM_RETURN_IF_ERROR(downsample2_rgb_u8(key_rgb_, c.width, c.height, key_small_));
    small = key_small_;
  }
  const size_t P = static_cast<size_t>(c.cv_width()) * static_cast<size_t>(c.cv_height());
  for (size_t p = 0; p < P; ++p) {
    for (size_t ch = 0; ch < 3; ++ch)
      key_f32_[ch * P + p] = geometry::u8_to_unit(small[3 * p + ch]);
  }
  has_keyframe_ = true;
  return Status::kOk;
}

Status Mapper::add_frame(const uint8_t* rgb, const geometry::Se3& world_to_frame) {
  if (!ready_) return error_.set(Status::kInvalidArgument, "mapper: not initialised");
  if (rgb == nullptr) return error_.set(Status::kInvalidArgument, "mapper: null frame image");
  const CostVolumeConfig& c = options_.cost_volume;
  const int32_t cap = c.frames;
  int32_t slot;
  if (count_ < cap) {
    slot = (head_ + count_) % cap;
    ++count_;
  } else {
    slot = head_;  // overwrite the oldest
    head_ = (head_ + 1) % cap;
  }
  const size_t stride =
      arena_align_up(static_cast<size_t>(c.width) * static_cast<size_t>(c.height) * 3);
  std::memcpy(frames_rgb_ + static_cast<size_t>(slot) * stride, rgb,
              static_cast<size_t>(c.width) * static_cast<size_t>(c.height) * 3);
  poses_[slot] = world_to_frame;
  return Status::kOk;
}

const geometry::Se3& Mapper::frame_pose(int32_t i) const {
  const int32_t cap = options_.cost_volume.frames > 0 ? options_.cost_volume.frames : 1;
  return poses_[(head_ + i) % cap];
}

const uint8_t* Mapper::frame_image(int32_t i) const {
  const CostVolumeConfig& c = options_.cost_volume;
  const int32_t cap = c.frames > 0 ? c.frames : 1;
  const size_t stride =
      arena_align_up(static_cast<size_t>(c.width) * static_cast<size_t>(c.height) * 3);
  return frames_rgb_ + static_cast<size_t>((head_ + i) % cap) * stride;
}

// ---------------------------------------------------------------------------------------------
// Depth

Status Mapper::build_cost_volume_f32(CostVolumeBand band, const float* base, int32_t n) {
  CostVolumeConfig cfg = options_.cost_volume;
  cfg.band = band;
  const Status s = cost_volume_f32(cfg, options_.intrinsics, key_rgb_, cv_frames_, n, base,
                                   cost_f32_, labels_f32_, cv_scratch_, cv_scratch_bytes_);
  ++stats_.cost_volume_calls;
  if (s != Status::kOk) return error_.set(s, "mapper: float cost volume failed");
  return Status::kOk;
}

Status Mapper::run_engine(int32_t net, const ConstByteSpan* inputs, int32_t num_inputs) {
  Engine& e = engines_[net];
  ByteSpan outs[kMaxOutputs];
  const int32_t n_out = models_[net].num_outputs();
  for (int32_t k = 0; k < n_out; ++k) outs[k] = ByteSpan{outputs_[net][k], e.output_bytes(k)};
  const Status s = e.run(inputs, num_inputs, outs, n_out);
  if (s != Status::kOk) {
    return error_.set(s, "mapper: %s network failed at op %d: %s", kArch[net], e.last_error_op(),
                      e.last_error().message());
  }
  return Status::kOk;
}

Status Mapper::stage_estimator(DepthStage stage, int32_t iteration, const float* depth_in,
                               float* depth_out) {
  DepthStageInputs in;
  in.stage = stage;
  in.iteration = iteration;
  in.width = depth_width();
  in.height = depth_height();
  in.labels = options_.cost_volume.labels;
  in.key_image = key_f32_;
  in.cost = cost_f32_;
  in.label_depth = labels_f32_;
  in.depth = depth_in;
  const Status s = estimator_->estimate(in, depth_out);
  if (s != Status::kOk) {
    return error_.set(s, "mapper: depth estimator failed (stage %d, iteration %d)",
                      static_cast<int>(stage), iteration);
  }
  return Status::kOk;
}

namespace {

// NHWC float network input from the planar float keyframe and costs: channels RGB, [extra],
// C_0..C_{N-1}. `extra` (h×w) is the refine input's D_nb1 (null for FB / NB).
void fill_f32_input(const float* key, const float* extra, const float* C, size_t P, int32_t N,
                    float* out) {
  const size_t ch = static_cast<size_t>(N) + (extra != nullptr ? 4 : 3);
  const size_t c0 = extra != nullptr ? 4 : 3;
  for (size_t p = 0; p < P; ++p) {
    float* o = out + p * ch;
    o[0] = key[p];
    o[1] = key[P + p];
    o[2] = key[2 * P + p];
    if (extra != nullptr) o[3] = finite_or_zero(extra[p]);
    for (size_t l = 0; l < static_cast<size_t>(N); ++l) o[c0 + l] = C[l * P + p];
  }
}

}  // namespace

Status Mapper::run_fb(int32_t n) {
  const CostVolumeConfig& c = options_.cost_volume;
  const size_t P = static_cast<size_t>(c.cv_width()) * static_cast<size_t>(c.cv_height());
  if (estimator_ != nullptr) {
    DEEPTAM_RETURN_IF_ERROR(build_cost_volume_f32(CostVolumeBand::kFixed, nullptr, n));
    return stage_estimator(DepthStage::kFixedBand, 0, nullptr, depth_);
  }
  Engine& e = engines_[kMapperFb];
  const int32_t ii = in_index_[kMapperFb];
  const TensorView nv = e.input_view(ii);
  TensorView v = nv;
  v.data = net_input_;
  v.pixel_stride = v.c;
  v.h = c.cv_height();  // the cost volume fills the top rows
  pad_input_rows(nv, net_input_, P);
  if (s8_input_[kMapperFb]) {
    CostVolumeConfig cfg = c;
    cfg.band = CostVolumeBand::kFixed;
    const Status s =
        cost_volume_s8(cfg, cvq_[kMapperFb], options_.intrinsics, key_rgb_, cv_frames_, n, nullptr,
                       v, cv_scratch_, cv_scratch_bytes_, cost_volume_pool());
    ++stats_.cost_volume_calls;
    if (s != Status::kOk) return error_.set(s, "mapper: fixed-point cost volume failed");
  } else {
    DEEPTAM_RETURN_IF_ERROR(build_cost_volume_f32(CostVolumeBand::kFixed, nullptr, n));
    fill_f32_input(key_f32_, nullptr, cost_f32_, P, c.labels, static_cast<float*>(net_input_));
  }
  const ConstByteSpan in{net_input_, e.input_bytes(ii)};
  DEEPTAM_RETURN_IF_ERROR(run_engine(kMapperFb, &in, 1));
  bool raw = false;
  const int32_t oi = primary_output(models_[kMapperFb], kMapperFb, c.labels, &raw);
  const TensorView ov = e.output_view(oi);
  const void* od = outputs_[kMapperFb][oi];
  for (size_t p = 0; p < P; ++p) {
    float s = dequantize(ov, od, p);
    if (raw) s = std::fabs(std::tanh(s));
    depth_[p] = kFbDepthMin + kFbDepthRange * s;
  }
  return Status::kOk;
}

Status Mapper::run_nb_iteration(int32_t iteration, int32_t n) {
  const CostVolumeConfig& c = options_.cost_volume;
  CostVolumeConfig nb = c;
  nb.band = CostVolumeBand::kNarrow;
  const size_t P = static_cast<size_t>(c.cv_width()) * static_cast<size_t>(c.cv_height());
  const int32_t N = c.labels;
  if (estimator_ != nullptr) {
    DEEPTAM_RETURN_IF_ERROR(build_cost_volume_f32(CostVolumeBand::kNarrow, depth_, n));
    DEEPTAM_RETURN_IF_ERROR(stage_estimator(DepthStage::kNarrowBand, iteration, depth_, d_nb1_));
    return stage_estimator(DepthStage::kRefine, iteration, d_nb1_, depth_);
  }
  // One float cost volume serves both float consumers of this iteration.
  if (!s8_input_[kMapperNb] || !s8_input_[kMapperRefine]) {
    DEEPTAM_RETURN_IF_ERROR(build_cost_volume_f32(CostVolumeBand::kNarrow, depth_, n));
  }
  // ---- NB ----
  {
    Engine& e = engines_[kMapperNb];
    const int32_t ii = in_index_[kMapperNb];
    const TensorView nv = e.input_view(ii);
    TensorView v = nv;
    v.data = net_input_;
    v.pixel_stride = v.c;
    v.h = c.cv_height();
    pad_input_rows(nv, net_input_, P);
    if (s8_input_[kMapperNb]) {
      const Status s =
          cost_volume_s8(nb, cvq_[kMapperNb], options_.intrinsics, key_rgb_, cv_frames_, n, depth_,
                         v, cv_scratch_, cv_scratch_bytes_, cost_volume_pool());
      ++stats_.cost_volume_calls;
      if (s != Status::kOk) return error_.set(s, "mapper: fixed-point cost volume failed");
    } else {
      fill_f32_input(key_f32_, nullptr, cost_f32_, P, N, static_cast<float*>(net_input_));
    }
    ConstByteSpan ins[2];
    ins[ii] = ConstByteSpan{net_input_, e.input_bytes(ii)};
    int32_t num_in = 1;
    if (dprev_index_ >= 0) {
      const TensorView dv = e.input_view(dprev_index_);
      if (dv.dtype == DType::kF32) {
        float* d = static_cast<float*>(dprev_input_);
        for (size_t p = 0; p < P; ++p) d[p] = finite_or_zero(depth_[p]);
      } else {
        int8_t* d = static_cast<int8_t*>(dprev_input_);
        for (size_t p = 0; p < P; ++p) d[p] = quantize_value(depth_[p], dv.quant, 0);
      }
      pad_input_rows(dv, dprev_input_, P);
      ins[dprev_index_] = ConstByteSpan{dprev_input_, e.input_bytes(dprev_index_)};
      num_in = 2;
    }
    DEEPTAM_RETURN_IF_ERROR(run_engine(kMapperNb, ins, num_in));
    const int32_t oi = out_index_[kMapperNb];
    if (oi >= 0) {
      const TensorView ov = e.output_view(oi);
      for (size_t p = 0; p < P; ++p) d_nb1_[p] = dequantize(ov, outputs_[kMapperNb][oi], p);
    } else {
      // No soft-argmin in the graph: the float reference on the dequantized learned cost.
      const TensorView lv = e.output_view(nb_cost_output_);
      const size_t count = P * static_cast<size_t>(N);
      for (size_t i = 0; i < count; ++i) {
        tmp_f32_[i] = dequantize(lv, outputs_[kMapperNb][nb_cost_output_], i);
      }
      soft_argmin_depth(tmp_f32_, nb, depth_, static_cast<int32_t>(P), d_nb1_);
    }
  }
  // ---- refine ----
  Engine& e = engines_[kMapperRefine];
  const int32_t ii = in_index_[kMapperRefine];
  const TensorView nv = e.input_view(ii);
  TensorView v = nv;
  v.data = net_input_;
  v.pixel_stride = v.c;
  v.h = c.cv_height();
  pad_input_rows(nv, net_input_, P);
  if (s8_input_[kMapperRefine]) {
    const Status s =
        cost_volume_s8(nb, cvq_[kMapperRefine], options_.intrinsics, key_rgb_, cv_frames_, n,
                       depth_, v, cv_scratch_, cv_scratch_bytes_, cost_volume_pool());
    ++stats_.cost_volume_calls;
    if (s != Status::kOk) return error_.set(s, "mapper: fixed-point cost volume failed");
    int8_t* o = static_cast<int8_t*>(net_input_);
    const size_t ch = static_cast<size_t>(v.c);
    for (size_t p = 0; p < P; ++p) o[p * ch + 3] = quantize_value(d_nb1_[p], v.quant, 3);
  } else {
    fill_f32_input(key_f32_, d_nb1_, cost_f32_, P, N, static_cast<float*>(net_input_));
  }
  const ConstByteSpan in{net_input_, e.input_bytes(ii)};
  DEEPTAM_RETURN_IF_ERROR(run_engine(kMapperRefine, &in, 1));
  const int32_t oi = out_index_[kMapperRefine];
  const TensorView ov = e.output_view(oi);
  for (size_t p = 0; p < P; ++p) depth_[p] = dequantize(ov, outputs_[kMapperRefine][oi], p);
  return Status::kOk;
}

Status Mapper::compute_depth(int32_t nb_iterations, float* inverse_depth) {
  if (!ready_ || !has_keyframe_ || count_ == 0 || inverse_depth == nullptr) {
    return error_.set(
        Status::kInvalidArgument, "mapper: %s",
        !ready_ ? "not initialised"
                : (!has_keyframe_ ? "no keyframe set"
                                  : (count_ == 0 ? "no buffered frames" : "null output")));
  }
  if (nb_iterations < 0 || nb_iterations > kMaxNarrowBandIterations) {
    return error_.set(Status::kInvalidArgument, "mapper: %d narrow-band iterations outside 0..%d",
                      nb_iterations, kMaxNarrowBandIterations);
  }
  if (nb_iterations > 0 && options_.fixed_band_only && estimator_ == nullptr) {
    return error_.set(Status::kInvalidArgument,
                      "mapper: %d narrow-band iterations asked of a fixed-band-only mapper",
                      nb_iterations);
  }
  stats_ = MapperStats{};
  const int32_t n = count_;
  for (int32_t i = 0; i < n; ++i) {
    cv_frames_[i].rgb = frame_image(i);
    cost_volume_frame_pose(key_pose_, frame_pose(i), &cv_frames_[i].R, &cv_frames_[i].t);
  }
  DEEPTAM_RETURN_IF_ERROR(run_fb(n));
  for (int32_t it = 0; it < nb_iterations; ++it) DEEPTAM_RETURN_IF_ERROR(run_nb_iteration(it, n));
  const size_t P = static_cast<size_t>(depth_width()) * static_cast<size_t>(depth_height());
  int64_t valid = 0;
  for (size_t p = 0; p < P; ++p) {
    inverse_depth[p] = depth_[p];
    if (std::isfinite(depth_[p]) && depth_[p] > 0.0f) ++valid;
  }
  stats_.frames_used = n;
  stats_.nb_iterations = nb_iterations;
  stats_.valid_pixels = valid;
  return Status::kOk;
}

// ---------------------------------------------------------------------------------------------
// Helpers

void cost_volume_argmin_depth(const float* C, const float* Z, int32_t labels, int32_t pixels,
                              float* inverse_depth) {
  const size_t P = static_cast<size_t>(pixels);
  for (size_t p = 0; p < P; ++p) {
    int32_t best = 0;
    float best_c = C[p];
    bool any = C[p] != 0.0f;
    for (int32_t l = 1; l < labels; ++l) {
      const float v = C[static_cast<size_t>(l) * P + p];
      any = any || v != 0.0f;
      if (v < best_c) {
        best_c = v;
        best = l;
      }
    }
    inverse_depth[p] = any ? Z[static_cast<size_t>(best) * P + p] : 0.0f;
  }
}

void soft_argmin_depth(const float* L, const CostVolumeConfig& config, const float* base,
                       int32_t pixels, float* inverse_depth) {
  const int32_t N = config.labels;
  float lambda[kMaxCostVolumeLabels];
  for (int32_t l = 0; l < N; ++l) lambda[l] = cost_volume_label_scale(config, l);
  for (int32_t p = 0; p < pixels; ++p) {
    const float* x = L + static_cast<size_t>(p) * static_cast<size_t>(N);
    float m = -x[0];
    for (int32_t l = 1; l < N; ++l) m = std::max(m, -x[l]);
    float num = 0.0f, den = 0.0f;
    for (int32_t l = 0; l < N; ++l) {
      const float e = std::exp(-x[l] - m);
      num += e * lambda[l];
      den += e;
    }
    const float b = base != nullptr ? finite_or_zero(base[p]) : 1.0f;
    inverse_depth[p] = b * (num / den);
  }
}

}  // namespace mapping
}  // namespace deeptam
