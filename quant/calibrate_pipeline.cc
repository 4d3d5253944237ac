// Calibration through the float pipeline: a MotionEstimator / DepthEstimator that runs the float
// graphs with GraphRunner (the same engine the pipeline uses) and records what they receive.
#include "quant/calibrate_pipeline.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "deeptam/dispatch.h"
#include "deeptam/geometry/camera.h"
#include "deeptam/mapping/mapper.h"
#include "deeptam/tracking/tracker.h"
#include "quant/deeptam_graphs.h"

namespace deeptam {
namespace quant {
namespace {

struct AlignedFree {
  void operator()(void* p) const { std::free(p); }
};
using Arena = std::unique_ptr<uint8_t, AlignedFree>;
Arena make_arena(size_t bytes) {
  return Arena(static_cast<uint8_t*>(std::aligned_alloc(64, (bytes + 63) / 64 * 64 + 64)));
}

Status fail(std::string* error, Status s, const std::string& msg) {
  if (error != nullptr) *error = msg;
  return s;
}

const GraphTensor& input_tensor(const Graph& g, size_t i) {
  return g.tensors[static_cast<size_t>(g.inputs[i])];
}

// Index of the first graph output whose name contains `part`, or -1.
int32_t output_containing(const Graph& g, const char* part) {
  for (size_t i = 0; i < g.outputs.size(); ++i) {
    if (g.tensors[static_cast<size_t>(g.outputs[i])].name.find(part) != std::string::npos) {
      return static_cast<int32_t>(i);
    }
  }
  return -1;
}

float finite_or_zero(float v) { return std::isfinite(v) ? v : 0.0f; }

Status check_levels(const PipelineOptions& o, std::string* error) {
  if (o.tracking_levels < 1 || o.tracking_levels > tracking::kNumLevels) {
    return fail(error, Status::kInvalidArgument,
                "tracking_levels " + std::to_string(o.tracking_levels) + " is not in 1..3");
  }
  return Status::kOk;
}

// ---- tracking --------------------------------------------------------------------------------

class RecordingMotion : public tracking::MotionEstimator {
 public:
  Status init(const Graph levels[3], int32_t num_levels, std::string* error) {
    for (int l = 0; l < num_levels; ++l) {
      const Graph& g = levels[l];
      motion_[l] = output_containing(g, "motion_predict");
      if (motion_[l] < 0 || g.inputs.size() != 2) {
        return fail(error, Status::kInvalidArgument,
                    "tracking" + std::to_string(l + 1) +
                        ": expected inputs flow_input, depth_input and output motion_predict");
      }
      for (size_t i = 0; i < 2; ++i) {
        const std::string& n = input_tensor(g, i).name;
        if (n != "flow_input" && n != "depth_input") {
          return fail(error, Status::kInvalidArgument,
                      "tracking" + std::to_string(l + 1) + ": unexpected graph input '" + n + "'");
        }
      }
      DEEPTAM_RETURN_IF_ERROR(runners_[l].load(g, error));
      graphs_[l] = &g;
    }
    return Status::kOk;
  }

  Status estimate(const tracking::LevelInputs& in, float* hypotheses) override {
    const int l = in.level - 1;
    const Graph& g = *graphs_[l];
    const size_t pixels = static_cast<size_t>(in.width) * static_cast<size_t>(in.height);
    std::vector<const void*> ptrs(2);
    for (size_t i = 0; i < 2; ++i) {
      const bool flow = input_tensor(g, i).name == "flow_input";
      ptrs[i] = flow ? static_cast<const void*>(in.flow_input) : in.depth_input;
      if (static_cast<size_t>(input_tensor(g, i).elements()) != pixels * (flow ? 14 : 2)) {
        error_ = "tracking" + std::to_string(in.level) + ": input size does not match the level";
        return Status::kInvalidArgument;
      }
    }
    if (record != nullptr) {
      CalibSample s;
      s.inputs["flow_input"].assign(in.flow_input, in.flow_input + pixels * 14);
      s.inputs["depth_input"].assign(in.depth_input, in.depth_input + pixels * 2);
      record[l].push_back(std::move(s));
    }
    std::vector<std::vector<float>> outs;
    DEEPTAM_RETURN_IF_ERROR(runners_[l].run(ptrs, &outs, &error_));
    const std::vector<float>& o = outs[static_cast<size_t>(motion_[l])];
    if (o.size() != static_cast<size_t>(tracking::kNumHypotheses * 6)) {
      error_ = "motion_predict has the wrong size";
      return Status::kInvalidArgument;
    }
    for (size_t i = 0; i < o.size(); ++i) hypotheses[i] = tracking::kMotionScale * o[i];
    return Status::kOk;
  }

  std::vector<CalibSample>* record = nullptr;  ///< [3], or nullptr: do not record this frame
  std::string error_;

 private:
  GraphRunner runners_[3];
  const Graph* graphs_[3] = {nullptr, nullptr, nullptr};
  int32_t motion_[3] = {-1, -1, -1};
};

// Feeds `frames` through a SequenceTracker over an initialised `tracker`. before(i) runs
// before frame i.
Status drive_tracker(tracking::Tracker* tracker, const std::vector<PipelineFrame>& frames,
                     std::vector<geometry::Se3>* poses, const std::function<void(size_t)>& before,
                     std::string* error, const ProgressFn& progress) {
  if (frames.size() < 2) return fail(error, Status::kInvalidArgument, "need at least 2 frames");
  tracking::SequenceTracker seq;
  tracking::SequenceOptions so;
  if (frames[0].has_pose) so.init_pose = frames[0].world_to_camera;
  DEEPTAM_RETURN_IF_ERROR(seq.init(tracker, so));
  const int32_t W = tracker->options().width, H = tracker->options().height;
  for (size_t i = 0; i < frames.size(); ++i) {
    const PipelineFrame& f = frames[i];
    if (f.rgb.size() != static_cast<size_t>(W) * static_cast<size_t>(H) * 3) {
      return fail(error, Status::kInvalidArgument,
                  "frame " + std::to_string(f.index) + " is not at the canonical size");
    }
    if (before) before(i);
    tracking::FrameResult fr;
    const geometry::ImageRef im{f.rgb.data(), geometry::ImageFormat::kRgbU8Hwc, W, H};
    const Status s =
        seq.feed_frame(im, f.inverse_depth.empty() ? nullptr : f.inverse_depth.data(), &fr);
    if (s != Status::kOk) {
      return fail(error, s,
                  "frame " + std::to_string(f.index) + ": " + tracker->last_error().message());
    }
    if (poses != nullptr) poses->push_back(fr.world_to_camera);
    if (progress) progress("track", static_cast<int>(i + 1), static_cast<int>(frames.size()));
  }
  return Status::kOk;
}

// ---- mapping ---------------------------------------------------------------------------------

// NHWC float network input: RGB, [extra], C_0..C_{N-1} (the Mapper's fill_f32_input).
void pack_input(const float* key, const float* extra, const float* C, size_t P, int32_t N,
                std::vector<float>* out) {
  const size_t c0 = extra != nullptr ? 4 : 3;
  const size_t ch = static_cast<size_t>(N) + c0;
  out->assign(P * ch, 0.0f);
  for (size_t p = 0; p < P; ++p) {
    float* o = out->data() + p * ch;
    o[0] = key[p];
    o[1] = key[P + p];
    o[2] = key[2 * P + p];
    if (extra != nullptr) o[3] = finite_or_zero(extra[p]);
    for (size_t l = 0; l < static_cast<size_t>(N); ++l) o[c0 + l] = C[l * P + p];
  }
}

class RecordingDepth : public mapping::DepthEstimator {
 public:
  Status init(const Graph nets[3], const mapping::CostVolumeConfig& cfg, bool fixed_band_only,
              std::string* error) {
    cfg_ = cfg;
    static const char* const kInput[3] = {"fb_input", "nb_input", "refine_input"};
    for (int k = 0; k < (fixed_band_only ? 1 : 3); ++k) {
      graphs_[k] = &nets[k];
      DEEPTAM_RETURN_IF_ERROR(runners_[k].load(nets[k], error));
      bool found = false;
      for (size_t i = 0; i < nets[k].inputs.size(); ++i) {
        const std::string& n = input_tensor(nets[k], i).name;
        if (n == kInput[k])
          found = true;
        else if (!(k == 1 && n == "d_prev")) {
          return fail(error, Status::kInvalidArgument,
                      std::string(kInput[k]) + " model: unexpected input '" + n + "'");
        }
      }
      if (!found)
        return fail(error, Status::kInvalidArgument, std::string("no graph input ") + kInput[k]);
    }
    fb_out_ = output_containing(nets[0], "abs_tanh");
    if (fb_out_ < 0) {
      fb_out_ = output_containing(nets[0], "refine1/conv2");
      fb_raw_ = true;
    }
    if (fixed_band_only) {
      if (fb_out_ < 0) {
        return fail(error, Status::kInvalidArgument, "mapping_fb lacks the expected output");
      }
      return Status::kOk;
    }
    nb_out_ = output_containing(nets[1], "soft_argmin");
    for (size_t i = 0; i < nets[1].outputs.size() && nb_out_ < 0 && nb_cost_ < 0; ++i) {
      const GraphTensor& t = nets[1].tensors[static_cast<size_t>(nets[1].outputs[i])];
      if (t.channels() == cfg.labels) nb_cost_ = static_cast<int32_t>(i);
    }
    ref_out_ = output_containing(nets[2], "predict_depth0");
    if (ref_out_ < 0 && nets[2].outputs.size() == 1) ref_out_ = 0;
    if (fb_out_ < 0 || (nb_out_ < 0 && nb_cost_ < 0) || ref_out_ < 0) {
      return fail(error, Status::kInvalidArgument, "mapping models lack the expected outputs");
    }
    return Status::kOk;
  }

  Status estimate(const mapping::DepthStageInputs& in, float* inverse_depth) override {
    const size_t P = static_cast<size_t>(in.width) * static_cast<size_t>(in.height);
    const int k = in.stage == mapping::DepthStage::kFixedBand    ? 0
                  : in.stage == mapping::DepthStage::kNarrowBand ? 1
                                                                 : 2;
    if (graphs_[k] == nullptr) {
      error_ = "no network for this mapping stage (fixed band only)";
      return Status::kInvalidArgument;
    }
    const Graph& g = *graphs_[k];
    std::vector<float> main, dprev;
    pack_input(in.key_image, k == 2 ? in.depth : nullptr, in.cost, P, in.labels, &main);
    CalibSample s;
    std::vector<const void*> ptrs(g.inputs.size());
    for (size_t i = 0; i < g.inputs.size(); ++i) {
      const GraphTensor& t = input_tensor(g, i);
      std::vector<float>* v = &main;
      if (t.name == "d_prev") {
        dprev.resize(P);
        for (size_t p = 0; p < P; ++p) dprev[p] = finite_or_zero(in.depth[p]);
        v = &dprev;
      }
      if (static_cast<size_t>(t.elements()) != v->size()) {
        error_ = t.name + ": the mapping configuration does not match the model";
        return Status::kInvalidArgument;
      }
      ptrs[i] = v->data();
      if (record != nullptr) s.inputs[t.name] = *v;
    }
    if (record != nullptr) record[k].push_back(std::move(s));
    std::vector<std::vector<float>> outs;
    DEEPTAM_RETURN_IF_ERROR(runners_[k].run(ptrs, &outs, &error_));
    if (k == 0) {
      const std::vector<float>& o = outs[static_cast<size_t>(fb_out_)];
      for (size_t p = 0; p < P; ++p) {
        const float v = fb_raw_ ? std::fabs(std::tanh(o[p])) : o[p];
        inverse_depth[p] = mapping::kFbDepthMin + mapping::kFbDepthRange * v;
      }
    } else if (k == 1 && nb_out_ >= 0) {
      std::memcpy(inverse_depth, outs[static_cast<size_t>(nb_out_)].data(), P * sizeof(float));
    } else if (k == 1) {
      mapping::CostVolumeConfig nb = cfg_;
      nb.band = mapping::CostVolumeBand::kNarrow;
      mapping::soft_argmin_depth(outs[static_cast<size_t>(nb_cost_)].data(), nb, in.depth,
                                 static_cast<int32_t>(P), inverse_depth);
    } else {
      std::memcpy(inverse_depth, outs[static_cast<size_t>(ref_out_)].data(), P * sizeof(float));
    }
    return Status::kOk;
  }

  std::vector<CalibSample>* record = nullptr;  ///< [3]
  std::string error_;

 private:
  mapping::CostVolumeConfig cfg_;
  GraphRunner runners_[3];
  const Graph* graphs_[3] = {nullptr, nullptr, nullptr};
  int32_t fb_out_ = -1, nb_out_ = -1, nb_cost_ = -1, ref_out_ = -1;
  bool fb_raw_ = false;
};

// Labels and resolution from the fb model's metadata (as `deeptam run` reads them).
Status mapper_options(const Graph& fb, bool fixed_band_only, mapping::MapperOptions* o,
                      std::string* error) {
  o->fixed_band_only = fixed_band_only;
  const std::string labels = fb.meta_value("labels");
  const std::string res = fb.meta_value("resolution");
  int mw = 0, mh = 0;
  if (labels.empty() || std::sscanf(res.c_str(), "%dx%d", &mw, &mh) != 2) {
    return fail(error, Status::kInvalidArgument,
                "mapping_fb model lacks the 'labels' / 'resolution' metadata");
  }
  o->cost_volume.labels = std::atoi(labels.c_str());
  o->cost_volume.width = geometry::kCanonicalWidth;
  o->cost_volume.height = geometry::kCanonicalHeight;
  if (mw * 2 == geometry::kCanonicalWidth && mh * 2 == geometry::kCanonicalHeight) {
    o->cost_volume.resolution = mapping::CostVolumeResolution::kHalf;
  } else if (mw != geometry::kCanonicalWidth || mh != geometry::kCanonicalHeight) {
    return fail(error, Status::kInvalidArgument,
                "mapping resolution " + res + " is neither 320x240 nor 160x120");
  }
  return Status::kOk;
}

// Keyframe k_start, frames after it up to the next keyframe (at most the FIFO capacity).
Status drive_mapper(mapping::Mapper* mapper, const std::vector<PipelineFrame>& frames,
                    const PipelineOptions& po, std::vector<MappedKeyframe>* out, std::string* error,
                    const ProgressFn& progress) {
  const int32_t every = po.keyframe_every;
  if (every < 2 || frames.size() < 2) {
    return fail(error, Status::kInvalidArgument, "mapping needs keyframe_every >= 2 and 2 frames");
  }
  const int32_t w = mapper->depth_width(), h = mapper->depth_height();
  const size_t P = static_cast<size_t>(w) * static_cast<size_t>(h);
  const bool half = w * 2 == geometry::kCanonicalWidth;
  const int total = static_cast<int>((frames.size() - 1) / static_cast<size_t>(every) + 1);
  int done = 0;
  for (size_t k = 0; k + 1 < frames.size(); k += static_cast<size_t>(every)) {
    const PipelineFrame& key = frames[k];
    if (!key.has_pose)
      return fail(error, Status::kInvalidArgument, "mapping needs ground-truth poses");
    mapper->clear();
    DEEPTAM_RETURN_IF_ERROR(mapper->set_keyframe(key.rgb.data(), key.world_to_camera));
    for (size_t j = k + 1; j < frames.size() && j < k + static_cast<size_t>(every) &&
                           mapper->num_frames() < mapper->capacity();
         ++j) {
      if (!frames[j].has_pose)
        return fail(error, Status::kInvalidArgument, "mapping needs ground-truth poses");
      DEEPTAM_RETURN_IF_ERROR(mapper->add_frame(frames[j].rgb.data(), frames[j].world_to_camera));
    }
    MappedKeyframe m;
    m.frame_index = key.index;
    m.width = w;
    m.height = h;
    m.inverse_depth.resize(P);
    const int32_t nb = po.fixed_band_only ? 0 : po.nb_iterations;
    const Status s = mapper->compute_depth(nb, m.inverse_depth.data());
    if (s != Status::kOk) {
      return fail(error, s,
                  "keyframe " + std::to_string(key.index) + ": " + mapper->last_error().message());
    }
    if (!key.inverse_depth.empty()) {
      // GT at the cost-volume size: at half resolution the mean of the valid inverse depths of
      // each 2×2 block.
      m.gt_inverse_depth.assign(P, 0.0f);
      for (int32_t y = 0; y < h; ++y) {
        for (int32_t x = 0; x < w; ++x) {
          double sum = 0;
          int n = 0;
          const int s2 = half ? 2 : 1;
          for (int dy = 0; dy < s2; ++dy) {
            for (int dx = 0; dx < s2; ++dx) {
              const float v = key.inverse_depth[static_cast<size_t>(
                  (y * s2 + dy) * geometry::kCanonicalWidth + x * s2 + dx)];
              if (std::isfinite(v) && v > 0) sum += static_cast<double>(v), ++n;
            }
          }
          m.gt_inverse_depth[static_cast<size_t>(y * w + x)] =
              n > 0 ? static_cast<float>(sum / n) : 0.0f;
        }
      }
    }
    if (out != nullptr) out->push_back(std::move(m));
    if (progress) progress("map", ++done, total);
  }
  return Status::kOk;
}

Status views_of(const Graph* graphs, int n, std::vector<ModelBlob>* blobs, ModelView* views,
                std::string* error) {
  blobs->resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    DtqWriter w;
    DEEPTAM_RETURN_IF_ERROR(graph_to_writer(graphs[i], &w, error));
    DEEPTAM_RETURN_IF_ERROR((*blobs)[static_cast<size_t>(i)].assign(w, error));
    ErrorInfo err;
    const ModelBlob& b = (*blobs)[static_cast<size_t>(i)];
    if (ModelView::parse(b.data(), b.size(), &views[i], &err) != Status::kOk) {
      return fail(error, Status::kInvalidArgument, err.message());
    }
  }
  return Status::kOk;
}

}  // namespace

Status collect_tracking_samples(const Graph levels[3], const std::vector<PipelineFrame>& frames,
                                const PipelineOptions& options, std::vector<CalibSample> out[3],
                                std::string* error, const ProgressFn& progress,
                                std::vector<geometry::Se3>* world_to_camera) {
  DEEPTAM_RETURN_IF_ERROR(check_levels(options, error));
  RecordingMotion est;
  DEEPTAM_RETURN_IF_ERROR(est.init(levels, options.tracking_levels, error));
  tracking::TrackerOptions topt;
  topt.levels = options.tracking_levels;
  size_t bytes = 0;
  DEEPTAM_RETURN_IF_ERROR(tracking::Tracker::required_arena_bytes(topt, &bytes));
  Arena arena = make_arena(bytes);
  tracking::Tracker tracker;
  if (tracker.init(&est, ByteSpan{arena.get(), bytes}, topt) != Status::kOk) {
    return fail(error, Status::kInvalidArgument, tracker.last_error().message());
  }
  const int32_t every = options.tracking_sample_every < 1 ? 1 : options.tracking_sample_every;
  if (world_to_camera != nullptr) world_to_camera->clear();
  const Status s = drive_tracker(
      &tracker, frames, world_to_camera,
      // Frame 0 bootstraps (no tracking); record frames 1, 1 + every, ...
      [&](size_t i) {
        est.record =
            (i + static_cast<size_t>(every) - 1) % static_cast<size_t>(every) == 0 ? out : nullptr;
      },
      error, progress);
  if (s != Status::kOk && !est.error_.empty()) *error += " (" + est.error_ + ")";
  return s;
}

Status track_sequence(const Graph levels[3], const std::vector<PipelineFrame>& frames,
                      const PipelineOptions& options, std::vector<geometry::Se3>* world_to_camera,
                      std::string* error, const ProgressFn& progress) {
  DEEPTAM_RETURN_IF_ERROR(check_levels(options, error));
  std::vector<ModelBlob> blobs;
  ModelView views[3];
  DEEPTAM_RETURN_IF_ERROR(views_of(levels, options.tracking_levels, &blobs, views, error));
  const KernelTable& k = default_kernels();
  tracking::TrackerOptions topt;
  topt.levels = options.tracking_levels;
  size_t bytes = 0;
  ErrorInfo err;
  if (tracking::Tracker::required_arena_bytes(views, k, k.runnable, topt, &bytes, &err) !=
      Status::kOk) {
    return fail(error, Status::kInvalidArgument, err.message());
  }
  Arena arena = make_arena(bytes);
  tracking::Tracker tracker;
  if (tracker.init(views, k, ByteSpan{arena.get(), bytes}, topt) != Status::kOk) {
    return fail(error, Status::kInvalidArgument, tracker.last_error().message());
  }
  world_to_camera->clear();
  return drive_tracker(&tracker, frames, world_to_camera, nullptr, error, progress);
}

Status collect_mapping_samples(const Graph nets[3], const std::vector<PipelineFrame>& frames,
                               const PipelineOptions& options, std::vector<CalibSample> out[3],
                               std::string* error, const ProgressFn& progress,
                               std::vector<MappedKeyframe>* keyframes) {
  mapping::MapperOptions mo;
  DEEPTAM_RETURN_IF_ERROR(mapper_options(nets[0], options.fixed_band_only, &mo, error));
  RecordingDepth est;
  DEEPTAM_RETURN_IF_ERROR(est.init(nets, mo.cost_volume, options.fixed_band_only, error));
  est.record = out;
  size_t bytes = 0;
  ErrorInfo err;
  if (mapping::Mapper::required_arena_bytes(mo, &bytes, &err) != Status::kOk) {
    return fail(error, Status::kInvalidArgument, err.message());
  }
  Arena arena = make_arena(bytes);
  mapping::Mapper mapper;
  if (mapper.init(&est, ByteSpan{arena.get(), bytes}, mo) != Status::kOk) {
    return fail(error, Status::kInvalidArgument, mapper.last_error().message());
  }
  if (keyframes != nullptr) keyframes->clear();
  const Status s = drive_mapper(&mapper, frames, options, keyframes, error, progress);
  if (s != Status::kOk && !est.error_.empty()) *error += " (" + est.error_ + ")";
  return s;
}

Status map_sequence(const Graph nets[3], const std::vector<PipelineFrame>& frames,
                    const PipelineOptions& options, std::vector<MappedKeyframe>* out,
                    std::string* error, const ProgressFn& progress) {
  mapping::MapperOptions mo;
  DEEPTAM_RETURN_IF_ERROR(mapper_options(nets[0], options.fixed_band_only, &mo, error));
  std::vector<ModelBlob> blobs;
  ModelView views[3];
  DEEPTAM_RETURN_IF_ERROR(views_of(nets, options.fixed_band_only ? 1 : 3, &blobs, views, error));
  const KernelTable& k = default_kernels();
  size_t bytes = 0;
  ErrorInfo err;
  if (mapping::Mapper::required_arena_bytes(views, k, k.runnable, mo, &bytes, &err) !=
      Status::kOk) {
    return fail(error, Status::kInvalidArgument, err.message());
  }
  Arena arena = make_arena(bytes);
  mapping::Mapper mapper;
  if (mapper.init(views, k, ByteSpan{arena.get(), bytes}, mo) != Status::kOk) {
    return fail(error, Status::kInvalidArgument, mapper.last_error().message());
  }
  out->clear();
  return drive_mapper(&mapper, frames, options, out, error, progress);
}

}  // namespace quant
}  // namespace deeptam
