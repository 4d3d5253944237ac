// deeptam run without --tracking-only / --mapping-only: the full loop of lib/system
// (cli/cmd_run.cc).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "cli/cli_util.h"
#include "cli/run_common.h"
#include "cli/sequence_helpers.h"
#include "cli/threads_option.h"
#include "deeptam/dispatch.h"
#include "deeptam/system/deeptam_system.h"
#include "ports/capture/calibration.h"

namespace deeptam {
namespace cli {
namespace {

struct KeyframeEntry {
  int32_t id = 0;
  int64_t frame_index = 0;  // rgb.txt order
  double timestamp = 0;
  std::string source;
  int mappings = 0;
  double map_ms = 0;        // last mapping
  double map_ms_total = 0;  // all its mappings (wall time of the frames that mapped it)
  int mapper_frames = 0;
};

// The mapping thread of --background-mapping: each task's wall time is its keyframe's mapping
// time in summary.json.
class TimedRunner final : public BackgroundRunner {
 public:
  Status start_thread() { return thread_.start_thread(); }
  void start(Task task, void* ctx) override {
    task_ = task;
    ctx_ = ctx;
    thread_.start(&TimedRunner::timed, this);
  }
  bool finished() const override { return thread_.finished(); }
  void wait() override { thread_.wait(); }
  double last_ms() const { return last_ms_; }  // of the last task, once it has finished

 private:
  static void timed(void* self) {
    TimedRunner* r = static_cast<TimedRunner*>(self);
    const SteadyClock::time_point t0 = SteadyClock::now();
    r->task_(r->ctx_);
    r->last_ms_ = ms_since(t0);
  }
  BackgroundThread thread_;
  Task task_ = nullptr;
  void* ctx_ = nullptr;
  double last_ms_ = 0;
};

// What a full-loop run has done so far, for its summary.json and its last line.
struct FullRun {
  LoadedModels models;
  system::SystemOptions sopt;
  // --background-mapping: the mapping pool and thread (declared before the arena and the system,
  // which must go first).
  WorkerPool mapping_pool;
  TimedRunner runner;
  bool background = false;
  size_t arena_bytes = 0;
  std::unique_ptr<uint8_t, AlignedFree> arena;
  system::DeepTamSystem sys;
  bool initialised = false;
  CanonicalFrames canon;
  std::vector<int64_t> frame_index;  // system frame number → rgb.txt index
  std::vector<double> frame_time;
  std::vector<double> frame_wall_ms;  // feed_frame's wall time per frame (mapping included)
  std::vector<KeyframeEntry> keyframes;
  int64_t total = 0;  // the source's frame count (-1: a camera)
  int64_t frames = 0, failures = 0, retracked = 0, lost = 0, mappings = 0;
  // Mappings inside feed_frame() and those frames' wall time (all of them without a runner; the
  // bootstrap's with one); frames that waited for, or ran beside, a background mapping.
  int64_t frame_mappings = 0, waited = 0, beside_mapping = 0;
  double t_read = 0, t_resample = 0, t_system = 0, t_map_total = 0, t_frame_mappings = 0;
  SteadyClock::time_point t_start;
};

// The six models and the system's options; with --background-mapping the threads split into a
// tracking pool and a mapping pool, and the mapping thread.
Status init_options(const RunOptions& o, FullRun* r) {
  DEEPTAM_RETURN_IF_ERROR(load_full_loop_models(o, &r->models));
  if (o.background_mapping.empty()) return full_loop_options(o, r->models, &r->sopt);
  int lag = 0;
  if (o.background_mapping != "ready") {
    char* end = nullptr;
    const long v = std::strtol(o.background_mapping.c_str(), &end, 10);
    if (end == o.background_mapping.c_str() || *end != '\0' || v < 1 || v > 1000) {
      return run_fail("--background-mapping",
                      "'" + o.background_mapping + "' is not ready or a frame count 1..1000");
    }
    lag = static_cast<int>(v);
  }
  if (o.threads < 0) return run_fail("--threads", std::to_string(o.threads) + " is negative");
  const int32_t n = resolve_threads(o.threads);
  const int32_t mapping_threads = std::max<int32_t>(1, n / 2);
  RunOptions tracking = o;
  tracking.threads = n - n / 2;
  DEEPTAM_RETURN_IF_ERROR(full_loop_options(tracking, r->models, &r->sopt));
  EngineOptions& me = r->sopt.mapper.engine;
  me.threads = mapping_threads;
  me.pool = nullptr;
  if (mapping_threads > 1) {
    if (r->mapping_pool.start(mapping_threads) != Status::kOk) {  // also refuses > kMaxThreads
      return run_fail("--threads",
                      "cannot start " + std::to_string(mapping_threads) + " mapping threads");
    }
    me.pool = &r->mapping_pool;
  }
  if (r->runner.start_thread() != Status::kOk) {
    return run_fail("--background-mapping", "cannot start the mapping thread");
  }
  r->sopt.mapping_runner = &r->runner;
  r->sopt.activate_after_frames = lag;
  r->background = true;
  return Status::kOk;
}

}  // namespace

Status load_full_loop_models(const RunOptions& o, LoadedModels* m) {
  for (int i = 0; i < 6; ++i) {
    if (i < 3 && i >= o.tracking_levels) continue;  // a coarse tracking model
    if (i > 3 && o.fixed_band_only) continue;
    DEEPTAM_RETURN_IF_ERROR(load_model(o, kFullLoopArch[i], &o.random_labels,
                                       "give --model DIR (tracking1.dtq tracking2.dtq "
                                       "tracking3.dtq mapping_fb.dtq mapping_nb.dtq "
                                       "mapping_refine.dtq) or --random-width W",
                                       i, m));
  }
  return Status::kOk;
}

Status full_loop_options(const RunOptions& o, const LoadedModels& models,
                         system::SystemOptions* out) {
  system::SystemOptions& sopt = *out;
  sopt.policy = o.policy;
  sopt.tracker.iterations = o.iterations;
  sopt.tracker.levels = o.tracking_levels;
  DEEPTAM_RETURN_IF_ERROR(engine_isa_options(o, &sopt.tracker.engine));
  sopt.mapper.engine = sopt.tracker.engine;
  // Labels and resolution from the fixed-band model.
  cost_volume_from_model(models.views[3], sopt.tracker.width, sopt.tracker.height,
                         &sopt.mapper.cost_volume);
  sopt.mapper.cost_volume.frames = mapping::kReferenceKeepFrames;
  sopt.nb_iterations = o.nb_iterations;
  sopt.mapper.fixed_band_only = o.fixed_band_only;
  sopt.refine_every = o.refine_every;
  sopt.sensor_depth_for_all_keyframes = o.sensor_depth_all;
  return Status::kOk;
}

namespace {

io::Json full_summary(const RunOptions& o, const FullRun& r, const BadFrames& bad,
                      const std::string& status) {
  const double wall_s = ms_since(r.t_start) / 1000.0;
  const double n = r.frames > 0 ? static_cast<double>(r.frames) : 1.0;
  const mapping::CostVolumeConfig& cv = r.sopt.mapper.cost_volume;
  io::Json js = summary_status_fields(status, r.frames, bad);
  js["sequence"] = o.sequence;
  js["frames_range"] = o.frames;
  js["mode"] = "tracking-and-mapping";
  js["model"] = r.models.desc;
  js["labels"] = cv.labels;
  js["cost_volume_resolution"] = resolution_name(cv.resolution);
  js["nb_iterations"] = r.sopt.nb_iterations;
  js["refine_every"] = r.sopt.refine_every;
  js["frames"] = r.frames;
  js["keyframes_created"] = r.initialised ? r.sys.keyframes() : 0;
  js["failures_flagged"] = r.failures;
  js["retracked"] = r.retracked;
  js["lost"] = r.lost;
  js["mappings"] = r.mappings;
  js["fps"] = wall_s > 0 ? static_cast<double>(r.frames) / wall_s : 0.0;
  js["ms_per_frame"] = {{"read", r.t_read / n},
                        {"resample", r.t_resample / n},
                        {"system", r.t_system / n},
                        {"total", wall_s * 1000.0 / n}};
  const double per_mapping = r.mappings > 0 ? r.t_map_total / static_cast<double>(r.mappings) : 0.0;
  js["ms_per_mapping_frame"] = per_mapping;
  js["arena_bytes"] = r.arena_bytes;
  // Wall time of DeepTamSystem::feed_frame: tracking frames (no mapping in them) and the
  // mappings (inside a frame, its tracking included; on the mapping thread, the task alone),
  // then every frame in order.
  double track_ms = 0, max_frame_ms = 0;
  for (double v : r.frame_wall_ms) {
    track_ms += v;
    max_frame_ms = std::max(max_frame_ms, v);
  }
  track_ms -= r.t_frame_mappings;
  const int64_t track_frames = r.frames - r.frame_mappings;
  js["threads"] = r.sopt.tracker.engine.threads + (r.background ? r.sopt.mapper.engine.threads : 0);
  js["background_mapping"] = r.background ? o.background_mapping : "off";
  if (r.background) {
    js["tracking_threads"] = r.sopt.tracker.engine.threads;
    js["mapping_threads"] = r.sopt.mapper.engine.threads;
    js["frames_beside_mapping"] = r.beside_mapping;
    js["frames_waited_for_mapping"] = r.waited;
  }
  js["wall_ms_per_tracking_frame"] =
      track_frames > 0 ? track_ms / static_cast<double>(track_frames) : 0.0;
  js["wall_ms_per_keyframe_mapping"] = per_mapping;
  js["frame_wall_ms_max"] = max_frame_ms;
  js["frame_wall_ms"] = r.frame_wall_ms;
  io::Json kfs = io::Json::array();
  for (const KeyframeEntry& k : r.keyframes) {
    kfs.push_back({{"id", k.id},
                   {"frame_index", k.frame_index},
                   {"timestamp", k.timestamp},
                   {"depth_source", k.source},
                   {"mappings", k.mappings},
                   {"mapper_frames", k.mapper_frames},
                   {"last_mapping_frame_ms", k.map_ms},
                   {"mapping_wall_ms", k.map_ms_total}});
  }
  js["keyframes"] = kfs;
  return js;
}

// The system over its arena, at the first frame: its ground truth (if any) is the initial pose.
Status init_system(const capture::Frame& frame, const RunEnd& end, FullRun* r) {
  if (frame.has_pose) {
    r->sopt.init_pose.R = frame.T_w2c.linear();
    r->sopt.init_pose.t = frame.T_w2c.translation();
  }
  const KernelTable& kernels = default_kernels();
  const ModelView* views = r->models.views;
  ErrorInfo err;
  if (system::DeepTamSystem::required_arena_bytes(views, views + 3, kernels, kernels.runnable,
                                                  r->sopt, &r->arena_bytes, &err) != Status::kOk) {
    return end.error("model", err.message());
  }
  r->arena = aligned_array<uint8_t>(r->arena_bytes);
  if (r->sys.init(views, views + 3, kernels, ByteSpan{r->arena.get(), r->arena_bytes}, r->sopt) !=
      Status::kOk) {
    return end.error("system", r->sys.last_error().message());
  }
  r->initialised = true;
  return Status::kOk;
}

// A frame that made or mapped a keyframe: its entry, and the active keyframe's files written
// (or rewritten) at the tracker / network resolution.
Status record_keyframe(const RunOptions& o, const system::SystemFrameResult& fr, double ms,
                       const std::string& kf_dir, const RunEnd& end, FullRun* r) {
  const size_t kfn = static_cast<size_t>(fr.keyframe_frame);
  KeyframeEntry* e = nullptr;
  for (KeyframeEntry& k : r->keyframes) {
    if (k.id == fr.keyframe_id) e = &k;
  }
  if (e == nullptr) {
    r->keyframes.push_back(KeyframeEntry{});
    e = &r->keyframes.back();
    e->id = fr.keyframe_id;
    e->frame_index = r->frame_index[kfn];
    e->timestamp = r->frame_time[kfn];
  }
  e->source = system::keyframe_depth_source_name(fr.depth_source);
  if (fr.keyframe_mapped) {
    ++e->mappings;
    e->map_ms = ms;
    e->map_ms_total += ms;
    e->mapper_frames = fr.mapper_frames;
  }
  std::string error;
  if (write_keyframe(o, kf_dir, e->frame_index, r->sys.keyframe_depth(), r->sys.keyframe_image(),
                     r->sys.keyframe_pose(), r->sopt.tracker.intrinsics, r->sopt.tracker.width,
                     r->sopt.tracker.height, &error) != Status::kOk) {
    return end.error("output", error);
  }
  return Status::kOk;
}

// One frame through DeepTamSystem: its pose appended to trajectory.txt, its keyframe's files.
Status system_frame(const RunOptions& o, const capture::Frame& frame, const RunEnd& end,
                    RunOutput* out, FullRun* r) {
  if (!r->initialised) DEEPTAM_RETURN_IF_ERROR(init_system(frame, end, r));
  SteadyClock::time_point t0 = SteadyClock::now();
  const float* sensor = nullptr;
  if (r->canon.resample(frame, !o.no_sensor_depth, &sensor) != Status::kOk) {
    return end.error("sequence", "frame " + std::to_string(frame.index) + " cannot be resampled");
  }
  r->t_resample += ms_since(t0);
  r->frame_index.push_back(frame.index);
  r->frame_time.push_back(frame.timestamp);
  t0 = SteadyClock::now();
  system::SystemFrameResult fr;
  if (r->sys.feed_frame(r->canon.rgb.data(), sensor, &fr) != Status::kOk) {
    return end.error("system", r->sys.last_error().message());
  }
  const double ms = ms_since(t0);
  r->t_system += ms;
  r->frame_wall_ms.push_back(ms);
  ++r->frames;
  r->failures += fr.tracking_failed;
  r->retracked += fr.retracked;
  r->lost += fr.lost;
  r->waited += fr.waited_for_mapping;
  r->beside_mapping += fr.mapping_keyframe >= 0;
  double map_ms = ms;
  if (fr.keyframe_mapped) {
    ++r->mappings;
    // With a runner only the bootstrap's mapping runs inside the frame.
    if (r->background && !fr.bootstrap_completed) {
      map_ms = r->runner.last_ms();
    } else {
      ++r->frame_mappings;
      r->t_frame_mappings += ms;
    }
    r->t_map_total += map_ms;
  }
  if (fr.new_keyframe || fr.keyframe_mapped) {
    DEEPTAM_RETURN_IF_ERROR(record_keyframe(o, fr, map_ms, out->keyframe_dir(), end, r));
  }
  std::string error;
  if (out->append_pose(stamped_pose(frame.timestamp, fr.world_to_camera), &error) != Status::kOk) {
    return end.error("output", error);
  }
  if (!o.quiet) {
    const double el = ms_since(r->t_start) / 1000.0;
    std::fprintf(stderr, "\rframe %lld/%lld  %.2f fps  %s  keyframes %d  failed %lld  lost %lld   ",
                 static_cast<long long>(r->frames), static_cast<long long>(r->total),
                 el > 0 ? static_cast<double>(r->frames) / el : 0.0,
                 system::system_state_name(fr.state), fr.keyframes,
                 static_cast<long long>(r->failures), static_cast<long long>(r->lost));
  }
  return Status::kOk;
}

}  // namespace

Status run_full(const RunOptions& o) {
  std::unique_ptr<FullRun> r(new FullRun);
  DEEPTAM_RETURN_IF_ERROR(init_options(o, r.get()));
  // init_pose is set once the first frame's ground truth is known (init_system).
  FrameInput input;
  DEEPTAM_RETURN_IF_ERROR(open_frames(o, &input));
  const capture::SourceInfo& info = input.source().info();
  r->canon.tool = kRunTool;
  DEEPTAM_RETURN_IF_ERROR(r->canon.init(capture::camera_calibration(info.calibration),
                                        r->sopt.tracker.intrinsics, r->sopt.tracker.width,
                                        r->sopt.tracker.height));
  RunOutput out;
  if (!out.open(o.out, /*trajectory=*/true, /*keyframes=*/true) ||
      (!o.export_ply.empty() && !make_output_dir(kRunTool, o.export_ply))) {
    return Status::kDeviceError;
  }
  r->t_start = SteadyClock::now();
  r->total = info.frame_count;
  BadFrames bad(bad_frame_policy(o), r->total, !o.quiet);
  const SummaryFn summary = [&](const std::string& status) {
    return full_summary(o, *r, bad, status);
  };
  const RunEnd end{&out, &summary, &r->frames, !o.quiet};
  DEEPTAM_RETURN_IF_ERROR(end.start());
  DEEPTAM_RETURN_IF_ERROR(frame_loop(
      &input, &bad, [&](const char* what, const std::string& msg) { return end.error(what, msg); },
      [&](const capture::Frame& f) { return system_frame(o, f, end, &out, r.get()); }, &r->t_read,
      nullptr));
  if (!o.quiet) std::fprintf(stderr, "\n");
  DEEPTAM_RETURN_IF_ERROR(end.finish());
  if (reported_stop() != 0) return Status::kOk;
  const double wall_s = ms_since(r->t_start) / 1000.0;
  std::printf(
      "%lld frames, %d keyframes (%lld mappings), %lld flagged failures, %lld re-tracked, "
      "%lld lost; %.2f fps; wrote %s/trajectory.txt, summary.json, keyframes/\n",
      static_cast<long long>(r->frames), r->initialised ? r->sys.keyframes() : 0,
      static_cast<long long>(r->mappings), static_cast<long long>(r->failures),
      static_cast<long long>(r->retracked), static_cast<long long>(r->lost),
      wall_s > 0 ? static_cast<double>(r->frames) / wall_s : 0.0, o.out.c_str());
  return Status::kOk;
}

}  // namespace cli
}  // namespace deeptam
