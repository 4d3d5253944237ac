// deeptam run --mapping-only --poses gt: keyframes mapped at the sequence's ground-truth poses,
// no tracking (cli/cmd_run.cc).
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "cli/cli_util.h"
#include "cli/run_common.h"
#include "cli/sequence_helpers.h"
#include "cli/stop_signal.h"
#include "deeptam/dispatch.h"
#include "ports/capture/calibration.h"

namespace deeptam {
namespace cli {
namespace {

constexpr int W = geometry::kCanonicalWidth, H = geometry::kCanonicalHeight;

// The network-free baseline through the Mapper's seam: FB and NB take the label of the smallest
// aggregated cost (mapping::cost_volume_argmin_depth), refine passes D_nb1 on. Its numbers say
// what the cost volumes alone give on the data, not what a trained network gives.
class ArgminOracle : public mapping::DepthEstimator {
 public:
  Status estimate(const mapping::DepthStageInputs& in, float* out) override {
    const int32_t P = in.width * in.height;
    if (in.stage == mapping::DepthStage::kRefine) {
      std::memcpy(out, in.depth, static_cast<size_t>(P) * sizeof(float));
      return Status::kOk;
    }
    mapping::cost_volume_argmin_depth(in.cost, in.label_depth, in.labels, P, out);
    return Status::kOk;
  }
};

// A mapping-only run: the canonical frames of the sequence with their poses, the mapper, and
// what it has mapped so far.
struct MappingRun {
  LoadedModels models;
  mapping::MapperOptions mopt;
  ArgminOracle oracle;
  size_t arena_bytes = 0;
  std::unique_ptr<uint8_t, AlignedFree> arena;
  mapping::Mapper mapper;
  std::vector<std::vector<uint8_t>> images;
  std::vector<geometry::Se3> poses;
  std::vector<int64_t> index;
  std::vector<double> stamp;
  std::unique_ptr<BadFrames> bad;  // of the frames read
  io::Json keyframes = io::Json::array();
  double ms_total = 0;
};

Status check_options(const RunOptions& o) {
  if (o.poses != "gt") {
    return run_fail("--poses", o.poses.empty()
                                   ? "--mapping-only needs --poses gt (the sequence's ground truth)"
                                   : "'" + o.poses + "' is not supported (only gt)");
  }
  if (o.keyframe_every < 1) return run_fail("--keyframe-every", "must be >= 1");
  if (o.mapping_frames < 1 || o.mapping_frames > mapping::kReferenceKeepFrames) {
    return run_fail("--mapping-frames",
                    "must be in 1.." + std::to_string(mapping::kReferenceKeepFrames));
  }
  if (o.frame_step < 1) return run_fail("--frame-step", "must be >= 1");
  return Status::kOk;
}

// The three mapping models (the fixed band alone for such a folder), or the oracle.
Status init_options(const RunOptions& o, MappingRun* r) {
  static const char* const kArch[3] = {"mapping_fb", "mapping_nb", "mapping_refine"};
  mapping::MapperOptions& mopt = r->mopt;
  mopt.cost_volume.frames = mapping::kReferenceKeepFrames;
  DEEPTAM_RETURN_IF_ERROR(engine_isa_options(o, &mopt.engine));
  if (o.argmin_oracle) {
    if (!o.model.empty()) return run_fail("--argmin-oracle", "excludes --model");
    r->models.desc = "argmin oracle (no networks)";
    mopt.cost_volume.labels = o.random_labels;
    mopt.cost_volume.resolution = o.random_resolution == "half"
                                      ? mapping::CostVolumeResolution::kHalf
                                      : mapping::CostVolumeResolution::kFull;
    return Status::kOk;
  }
  mopt.fixed_band_only = o.fixed_band_only;
  for (int i = 0; i < (o.fixed_band_only ? 1 : 3); ++i) {
    DEEPTAM_RETURN_IF_ERROR(load_model(o, kArch[i], &o.random_labels,
                                       "give --model DIR (mapping_fb.dtq mapping_nb.dtq "
                                       "mapping_refine.dtq), --random-width W or --argmin-oracle",
                                       i, &r->models));
  }
  cost_volume_from_model(r->models.views[0], W, H, &mopt.cost_volume);
  return Status::kOk;
}

// Every frame in range, canonical, with its ground-truth pose. Ground truth is this mode's
// input: a frame without it is a bad frame.
Status read_frames(const RunOptions& o, MappingRun* r) {
  FrameInput input;
  DEEPTAM_RETURN_IF_ERROR(open_frames(o, &input));
  const capture::SourceInfo& info = input.source().info();
  CanonicalFrames canon;
  canon.tool = kRunTool;
  DEEPTAM_RETURN_IF_ERROR(
      canon.init(capture::camera_calibration(info.calibration), r->mopt.intrinsics, W, H));
  r->bad.reset(new BadFrames(bad_frame_policy(o), info.frame_count, /*progress_line=*/false));
  BadFrames& bad = *r->bad;
  const FrameFn on_frame = [&](const capture::Frame& frame) {
    if (!frame.has_pose) {
      std::string error;
      const std::string why =
          "frame " + std::to_string(frame.index) + " has no ground-truth pose in the sequence";
      return bad.skip(why, &error) ? Status::kOk : run_fail("--poses gt", error);
    }
    const float* unused = nullptr;
    DEEPTAM_RETURN_IF_ERROR(canon.resample(frame, false, &unused));
    r->images.push_back(canon.rgb);
    geometry::Se3 T;
    T.R = frame.T_w2c.linear();
    T.t = frame.T_w2c.translation();
    r->poses.push_back(T);
    r->index.push_back(frame.index);
    r->stamp.push_back(frame.timestamp);
    return Status::kOk;
  };
  bool stopped = false;
  DEEPTAM_RETURN_IF_ERROR(frame_loop(&input, &bad, run_fail, on_frame, nullptr, &stopped));
  if (stopped) return report_stop(kRunTool, "while reading the sequence; nothing was mapped");
  if (r->images.size() < 2) return run_fail("sequence", "needs at least 2 frames in range");
  return Status::kOk;
}

Status init_mapper(const RunOptions& o, MappingRun* r) {
  ErrorInfo err;
  const KernelTable& kernels = default_kernels();
  const Status rs =
      o.argmin_oracle
          ? mapping::Mapper::required_arena_bytes(r->mopt, &r->arena_bytes, &err)
          : mapping::Mapper::required_arena_bytes(r->models.views, kernels, kernels.runnable,
                                                  r->mopt, &r->arena_bytes, &err);
  if (rs != Status::kOk) return run_fail("model", err.message());
  r->arena = aligned_array<uint8_t>(r->arena_bytes);
  const ByteSpan span{r->arena.get(), r->arena_bytes};
  const Status is = o.argmin_oracle ? r->mapper.init(&r->oracle, span, r->mopt)
                                    : r->mapper.init(r->models.views, kernels, span, r->mopt);
  if (is != Status::kOk) return run_fail("mapper", r->mapper.last_error().message());
  return Status::kOk;
}

io::Json mapping_summary(const RunOptions& o, const MappingRun& r, const std::string& status) {
  const mapping::CostVolumeConfig& cv = r.mopt.cost_volume;
  const size_t n = r.images.size();
  const size_t k = r.keyframes.size();
  io::Json js = summary_status_fields(status, static_cast<int64_t>(n), *r.bad);
  js["sequence"] = o.sequence;
  js["frames_range"] = o.frames;
  js["mode"] = "mapping-only";
  js["poses"] = "gt";
  js["model"] = r.models.desc;
  js["labels"] = cv.labels;
  js["cost_volume_resolution"] = resolution_name(cv.resolution);
  js["nb_iterations"] = o.nb_iterations;
  js["keyframe_every"] = o.keyframe_every;
  js["mapping_frames"] = o.mapping_frames;
  js["frame_step"] = o.frame_step;
  js["frames"] = n;
  js["arena_bytes"] = r.arena_bytes;
  js["ms_per_keyframe"] = k > 0 ? r.ms_total / static_cast<double>(k) : 0.0;
  js["keyframes"] = r.keyframes;
  return js;
}

// Maps keyframe k from the M frames after it (step S), writes its files and its summary entry.
Status map_keyframe(const RunOptions& o, size_t k, const std::string& kf_dir, const RunEnd& end,
                    MappingRun* r) {
  mapping::Mapper& mapper = r->mapper;
  const size_t n = r->images.size();
  const auto step = static_cast<size_t>(o.frame_step);  // >= 1 (check_options)
  mapper.clear();
  if (mapper.set_keyframe(r->images[k].data(), r->poses[k]) != Status::kOk) {
    return end.error("mapper", mapper.last_error().message());
  }
  size_t used = 0;
  for (int j = 1; j <= o.mapping_frames; ++j) {
    const size_t f = k + static_cast<size_t>(j) * step;
    if (f >= n) break;
    if (mapper.add_frame(r->images[f].data(), r->poses[f]) != Status::kOk) {
      return end.error("mapper", mapper.last_error().message());
    }
    ++used;
  }
  const int32_t w = mapper.depth_width(), h = mapper.depth_height();
  std::vector<float> d(static_cast<size_t>(w) * static_cast<size_t>(h));
  const SteadyClock::time_point t0 = SteadyClock::now();
  if (mapper.compute_depth(o.nb_iterations, d.data()) != Status::kOk) {
    return end.error("mapper", mapper.last_error().message());
  }
  const double ms = ms_since(t0);
  r->ms_total += ms;
  // Half resolution: nearest 2x upsampling to the 320x240 output grid (as lib/system does).
  std::vector<float> full(static_cast<size_t>(W) * static_cast<size_t>(H));
  for (int y = 0; y < H; ++y) {
    const int sy = std::min(h - 1, y * h / H);
    for (int x = 0; x < W; ++x) {
      const int sx = std::min(w - 1, x * w / W);
      full[static_cast<size_t>(y) * static_cast<size_t>(W) + static_cast<size_t>(x)] =
          d[static_cast<size_t>(sy) * static_cast<size_t>(w) + static_cast<size_t>(sx)];
    }
  }
  std::string error;
  if (write_keyframe(o, kf_dir, r->index[k], full.data(), r->images[k].data(), r->poses[k],
                     r->mopt.intrinsics, W, H, &error) != Status::kOk) {
    return end.error("output", error);
  }
  const io::Json frame_indices = {r->index[k + step], r->index[std::min(n - 1, k + used * step)]};
  r->keyframes.push_back({{"frame_index", r->index[k]},
                          {"timestamp", r->stamp[k]},
                          {"mapper_frames", used},
                          {"frame_indices", frame_indices},
                          {"valid_pixels", mapper.stats().valid_pixels},
                          {"ms", ms}});
  if (!o.quiet) {
    std::fprintf(stderr, "\rkeyframe %d (frame %lld, %d frames)  %.0f ms   ",
                 static_cast<int>(r->keyframes.size()), static_cast<long long>(r->index[k]),
                 static_cast<int>(used), ms);
  }
  return Status::kOk;
}

}  // namespace

Status run_mapping_only(const RunOptions& o) {
  DEEPTAM_RETURN_IF_ERROR(check_options(o));
  std::unique_ptr<MappingRun> r(new MappingRun);
  DEEPTAM_RETURN_IF_ERROR(init_options(o, r.get()));
  DEEPTAM_RETURN_IF_ERROR(read_frames(o, r.get()));
  if (reported_stop() != 0) return Status::kOk;
  DEEPTAM_RETURN_IF_ERROR(init_mapper(o, r.get()));
  RunOutput out;
  if (!out.open(o.out, /*trajectory=*/false, /*keyframes=*/true) ||
      (!o.export_ply.empty() && !make_output_dir(kRunTool, o.export_ply))) {
    return Status::kDeviceError;
  }
  const size_t n = r->images.size();
  const SummaryFn summary = [&](const std::string& status) {
    return mapping_summary(o, *r, status);
  };
  const int64_t frames_done = static_cast<int64_t>(n);
  const RunEnd end{&out, &summary, &frames_done, !o.quiet};
  DEEPTAM_RETURN_IF_ERROR(end.start());
  // Every K-th frame is a keyframe.
  const auto step = static_cast<size_t>(o.frame_step);
  for (size_t k = 0; k + step < n; k += static_cast<size_t>(o.keyframe_every)) {
    if (stop_signal() != 0) break;
    DEEPTAM_RETURN_IF_ERROR(map_keyframe(o, k, out.keyframe_dir(), end, r.get()));
  }
  if (!o.quiet) std::fprintf(stderr, "\n");
  DEEPTAM_RETURN_IF_ERROR(end.finish());
  if (reported_stop() != 0) return Status::kOk;
  const mapping::CostVolumeConfig& cv = r->mopt.cost_volume;
  const size_t k = r->keyframes.size();
  std::printf(
      "%lld frames, %d keyframes mapped at ground-truth poses (%s, %d labels, %s "
      "resolution, %d NB iterations), %.0f ms per keyframe; wrote %s/keyframes/, "
      "summary.json\n",
      static_cast<long long>(n), static_cast<int>(k), r->models.desc.c_str(), cv.labels,
      resolution_name(cv.resolution), o.nb_iterations,
      k > 0 ? r->ms_total / static_cast<double>(k) : 0.0, o.out.c_str());
  return Status::kOk;
}

}  // namespace cli
}  // namespace deeptam
