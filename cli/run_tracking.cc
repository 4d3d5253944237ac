// deeptam run --tracking-only: keyframe depth from the sequence (cli/cmd_run.cc).
#include <cstdio>
#include <string>

#include "cli/run_common.h"
#include "cli/sequence_helpers.h"
#include "deeptam/dispatch.h"
#include "host/io/durable_file.h"
#include "ports/capture/calibration.h"

namespace deeptam {
namespace cli {
namespace {

// What a tracking-only run has done so far, for its summary.json and its last line.
struct TrackingRun {
  LoadedModels models;
  tracking::TrackerOptions topt;
  size_t arena_bytes = 0;
  std::unique_ptr<uint8_t, AlignedFree> arena;
  tracking::Tracker tracker;
  tracking::SequenceTracker seq;
  tracking::SequenceOptions sopt;
  bool init_pose_set = false;
  CanonicalFrames canon;
  io::LineAppender frame_log;
  int64_t total = 0;  // the source's frame count (-1: a camera)
  int64_t frames = 0, tracked = 0, failures = 0, skipped_kf = 0;
  double t_read = 0, t_resample = 0, t_track = 0, quality_sum = 0;
  SteadyClock::time_point t_start;
};

// The models (tracking1..levels), the engine options and the tracker over its arena.
Status init_tracker(const RunOptions& o, TrackingRun* r) {
  for (int l = 0; l < o.tracking_levels; ++l) {
    DEEPTAM_RETURN_IF_ERROR(load_model(o, "tracking" + std::to_string(l + 1), nullptr,
                                       "give --model DIR (tracking1.dtq, tracking2.dtq, "
                                       "tracking3.dtq) or --random-width W",
                                       l, &r->models));
  }
  r->topt.iterations = o.iterations;
  r->topt.levels = o.tracking_levels;
  DEEPTAM_RETURN_IF_ERROR(engine_isa_options(o, &r->topt.engine));
  const KernelTable& kernels = default_kernels();
  ErrorInfo err;
  if (tracking::Tracker::required_arena_bytes(r->models.views, kernels, kernels.runnable, r->topt,
                                              &r->arena_bytes, &err) != Status::kOk) {
    return run_fail("model", err.message());
  }
  r->arena = aligned_array<uint8_t>(r->arena_bytes);
  if (r->tracker.init(r->models.views, kernels, ByteSpan{r->arena.get(), r->arena_bytes},
                      r->topt) != Status::kOk) {
    return run_fail("tracker", r->tracker.last_error().message());
  }
  return Status::kOk;
}

// --frame-log: the CSV's header, with every level's spread (0 for levels the model lacks):
// the quality signal's raw inputs.
Status open_frame_log(const std::string& path, io::LineAppender* log) {
  std::string head =
      "frame,timestamp,tracked,new_keyframe,failed,failure_reasons,quality,"
      "translation_spread_m,rotation_spread_rad,rendered_pixels,key_valid_pixels";
  for (int32_t l = 1; l <= tracking::kNumLevels; ++l) {
    head += ",translation_spread_m_l" + std::to_string(l) + ",rotation_spread_rad_l" +
            std::to_string(l);
  }
  std::string error;
  if (log->open(path, &error) != Status::kOk || log->append(head + "\n", &error) != Status::kOk) {
    return run_fail("--frame-log", error);
  }
  return Status::kOk;
}

// One --frame-log row.
std::string frame_log_row(const capture::Frame& frame, const tracking::FrameResult& fr,
                          int levels) {
  const tracking::LevelResult& last = fr.track.levels[levels - 1];
  char line[512];
  std::snprintf(line, sizeof line, "%lld,%.6f,%d,%d,%d,%u,%.9g,%.9g,%.9g,%lld,%lld",
                static_cast<long long>(frame.index), frame.timestamp, fr.tracked ? 1 : 0,
                fr.new_keyframe ? 1 : 0, fr.tracked && fr.track.failed ? 1 : 0,
                fr.track.failure_reasons, fr.tracked ? fr.track.quality : 1.0,
                last.translation_spread_m, last.rotation_spread_rad,
                static_cast<long long>(fr.track.rendered_pixels),
                static_cast<long long>(fr.track.key_valid_pixels));
  std::string row = line;
  for (const tracking::LevelResult& l : fr.track.levels) {
    std::snprintf(line, sizeof line, ",%.9g,%.9g", l.translation_spread_m, l.rotation_spread_rad);
    row += line;
  }
  return row + "\n";
}

io::Json tracking_summary(const RunOptions& o, const TrackingRun& r, const BadFrames& bad,
                          const std::string& status) {
  const double wall_s = ms_since(r.t_start) / 1000.0;
  const double n = r.frames > 0 ? static_cast<double>(r.frames) : 1.0;
  io::Json kernels = io::Json::array();
  for (int l = 1; l <= tracking::kNumLevels; ++l) {
    const Engine* e = r.tracker.engine(l);
    kernels.push_back(e != nullptr && e->num_ops() > 0 ? e->kernel_name(0) : "");
  }
  io::Json js = summary_status_fields(status, r.frames, bad);
  js["sequence"] = o.sequence;
  js["frames_range"] = o.frames;
  js["mode"] = "tracking-only";
  js["model"] = r.models.desc;
  js["tracking_levels"] = o.tracking_levels;
  js["frames"] = r.frames;
  js["tracked"] = r.tracked;
  js["keyframes"] = r.seq.keyframes();
  js["keyframes_skipped_no_depth"] = r.skipped_kf;
  js["failures_flagged"] = r.failures;
  js["mean_quality"] = r.tracked > 0 ? r.quality_sum / static_cast<double>(r.tracked) : 0.0;
  js["fps"] = wall_s > 0 ? static_cast<double>(r.frames) / wall_s : 0.0;
  js["ms_per_frame"] = {{"read", r.t_read / n},
                        {"resample", r.t_resample / n},
                        {"track", r.t_track / n},
                        {"total", wall_s * 1000.0 / n}};
  js["arena_bytes"] = r.arena_bytes;
  js["iterations"] = o.iterations;
  js["keyframe_distance_m"] = o.policy.distance_threshold_m;
  js["keyframe_angle_deg"] = o.policy.angle_threshold_deg;
  js["first_op_kernels"] = kernels;
  return js;
}

// Tracks one frame: resampled, fed to the sequence tracker, its pose appended to
// trajectory.txt (and its row to --frame-log).
Status track_frame(const RunOptions& o, const capture::Frame& frame, const RunEnd& end,
                   RunOutput* out, TrackingRun* r) {
  SteadyClock::time_point t0 = SteadyClock::now();
  const float* key_depth = nullptr;
  if (r->canon.resample(frame, true, &key_depth) != Status::kOk) {
    return end.error("sequence", "frame " + std::to_string(frame.index) + " cannot be resampled");
  }
  r->t_resample += ms_since(t0);
  if (!r->seq.initialised() && !r->init_pose_set && frame.has_pose) {
    // The trajectory starts in the ground-truth frame (the reference example's init_pose).
    r->sopt.init_pose.R = frame.T_w2c.linear();
    r->sopt.init_pose.t = frame.T_w2c.translation();
    if (r->seq.init(&r->tracker, r->sopt) != Status::kOk) {
      return end.error("tracker", "init failed");
    }
    r->init_pose_set = true;
  }
  t0 = SteadyClock::now();
  tracking::FrameResult fr;
  const geometry::ImageRef im{r->canon.rgb.data(), geometry::ImageFormat::kRgbU8Hwc, r->topt.width,
                              r->topt.height};
  if (r->seq.feed_frame(im, key_depth, &fr) != Status::kOk) {
    return end.error("track", r->tracker.last_error().message());
  }
  r->t_track += ms_since(t0);
  ++r->frames;
  if (fr.tracked) {
    ++r->tracked;
    r->quality_sum += fr.track.quality;
    if (fr.track.failed) ++r->failures;
  }
  if (fr.keyframe_skipped_no_depth) ++r->skipped_kf;
  std::string error;
  if (out->append_pose(stamped_pose(frame.timestamp, fr.world_to_camera), &error) != Status::kOk) {
    return end.error("output", error);
  }
  if (r->frame_log.is_open() &&
      r->frame_log.append(frame_log_row(frame, fr, o.tracking_levels), &error) != Status::kOk) {
    return end.error("--frame-log", error);
  }
  if (!o.quiet) {
    const double el = ms_since(r->t_start) / 1000.0;
    std::fprintf(stderr, "\rframe %lld/%lld  %.1f fps  keyframes %d  failures %lld  q %.3f   ",
                 static_cast<long long>(r->frames), static_cast<long long>(r->total),
                 el > 0 ? static_cast<double>(r->frames) / el : 0.0, r->seq.keyframes(),
                 static_cast<long long>(r->failures), fr.tracked ? fr.track.quality : 1.0);
  }
  return Status::kOk;
}

}  // namespace

Status run_tracking_only(const RunOptions& o) {
  std::unique_ptr<TrackingRun> r(new TrackingRun);
  DEEPTAM_RETURN_IF_ERROR(init_tracker(o, r.get()));
  FrameInput input;
  DEEPTAM_RETURN_IF_ERROR(open_frames(o, &input));
  const capture::SourceInfo& info = input.source().info();
  r->canon.tool = kRunTool;
  DEEPTAM_RETURN_IF_ERROR(r->canon.init(capture::camera_calibration(info.calibration),
                                        r->topt.intrinsics, r->topt.width, r->topt.height));
  if (r->canon.plan.needs_padding) {
    std::fprintf(stderr,
                 "deeptam run: warning: the canonical crop leaves the image; the border "
                 "is padded (grey / invalid depth)\n");
  }
  RunOutput out;
  if (!out.open(o.out, /*trajectory=*/true, /*keyframes=*/false)) return Status::kDeviceError;
  r->sopt.policy = o.policy;
  if (r->seq.init(&r->tracker, r->sopt) != Status::kOk) {
    return run_fail("tracker", "sequence init failed");
  }
  if (!o.frame_log.empty()) DEEPTAM_RETURN_IF_ERROR(open_frame_log(o.frame_log, &r->frame_log));
  r->t_start = SteadyClock::now();
  r->total = info.frame_count;
  BadFrames bad(bad_frame_policy(o), r->total, !o.quiet);
  const SummaryFn summary = [&](const std::string& status) {
    return tracking_summary(o, *r, bad, status);
  };
  const RunEnd end{&out, &summary, &r->frames, !o.quiet};
  DEEPTAM_RETURN_IF_ERROR(end.start());
  DEEPTAM_RETURN_IF_ERROR(frame_loop(
      &input, &bad, [&](const char* what, const std::string& msg) { return end.error(what, msg); },
      [&](const capture::Frame& f) { return track_frame(o, f, end, &out, r.get()); }, &r->t_read,
      nullptr));
  if (!o.quiet) std::fprintf(stderr, "\n");
  std::string error;
  if (r->frame_log.close(&error) != Status::kOk) return end.error("--frame-log", error);
  DEEPTAM_RETURN_IF_ERROR(end.finish());
  if (reported_stop() != 0) return Status::kOk;
  const double wall_s = ms_since(r->t_start) / 1000.0;
  std::printf(
      "%lld frames, %d keyframes, %lld flagged failures, %.1f fps; wrote %s/trajectory.txt "
      "and summary.json\n",
      static_cast<long long>(r->frames), r->seq.keyframes(), static_cast<long long>(r->failures),
      wall_s > 0 ? static_cast<double>(r->frames) / wall_s : 0.0, o.out.c_str());
  return Status::kOk;
}

}  // namespace cli
}  // namespace deeptam
