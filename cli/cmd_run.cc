// deeptam run: track (and map) a recorded sequence (TUM RGB-D or 7-Scenes layout) or a live
// camera (--camera, cli/camera_source.h; not with --mapping-only).
//
//   deeptam run --sequence DIR [--frames A:B] --model DIR [--tracking-only] [--isa NAME] --out OUT
//
// Every mode writes as it goes (cli/run_output.h, docs/reliability.md "Outputs"): a stop by
// SIGINT/SIGTERM, a full disk or a bad recorded frame keeps what was done.
//
// Without --tracking-only: the full loop of lib/system (DeepTamSystem: tracking, keyframe
// policy, mapping of every new keyframe from the buffered frames; bootstrap from the first
// frame's sensor depth when the sequence has depth, else the small-motion bootstrap; lost
// tracking re-tracks against previous keyframes, then bootstraps again). --model DIR then also
// holds mapping_fb.dtq, mapping_nb.dtq and mapping_refine.dtq (labels and resolution are read
// from their metadata). Writes OUT/keyframes/NNNNNN.depth.png (16-bit, millimetres, 0 =
// invalid or beyond 65.535 m; NNNNNN = the keyframe's 0-based index in rgb.txt order) and
// NNNNNN.preview.png (colour-mapped inverse depth), rewritten when a keyframe is re-mapped,
// besides trajectory.txt and summary.json (with per-keyframe entries). docs/mapping.md.
//
// --tracking-only: keyframes take their depth from the sequence (the paper's isolated tracking
// evaluation, docs/design.md §6.3/§6.5); the initial pose is the ground truth of the first
// frame when the sequence has one (identity otherwise). --model DIR holds tracking1.dtq,
// tracking2.dtq and tracking3.dtq (as `deeptam convert --arch tracking` / `deeptam quantize`
// write them). Without --model, --random-width W builds float graphs with random weights (a
// plumbing check only). Writes OUT/trajectory.txt (TUM: timestamp tx ty tz qx qy qz qw,
// camera-to-world, one line per input frame) and OUT/summary.json.
//
// --mapping-only --poses gt: no tracking; keyframes every --keyframe-every K frames are mapped
// from the --mapping-frames M frames after them (every --frame-step S-th) at their ground-truth
// poses (the paper's isolated mapping evaluation, docs/design.md §10.4: length-10 sequences,
// dataset poses). --model DIR holds the three mapping models; --random-width W builds random
// float graphs; --argmin-oracle replaces the networks by the cost-volume argmin. Writes
// OUT/keyframes/ as the full loop does, and OUT/summary.json.
//
// --export-ply DIR (both mapping modes): DIR/NNNNNN.ply per keyframe, a binary little-endian
// coloured point cloud in world coordinates (lib/include/deeptam/mapping/point_cloud.h).
#include <CLI/CLI.hpp>


#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/geometry/resample.h"
#include "deeptam/mapping/mapper.h"
#include "deeptam/mapping/point_cloud.h"
#include "deeptam/system/deeptam_system.h"
#include "deeptam/tracking/tracker.h"
#include "host/dataset/dataset_source.h"
#include "host/dataset/trajectory.h"
#include "host/io/durable_file.h"
#include "host/io/image_io.h"
#include "quant/deeptam_graphs.h"
#include "ports/capture/calibration.h"
#include "cli/camera_source.h"
#include "cli/cli_util.h"
#include "cli/commands.h"
#include "cli/mapped_file.h"
#include "cli/model_dir.h"
#include "cli/run_output.h"
#include "cli/sequence_helpers.h"
#include "cli/stop_signal.h"
#include "cli/threads_option.h"

namespace deeptam {
namespace cli {
namespace {

struct RunOptions {
  std::string sequence, frames, model, out, isa, intrinsics, layout = "auto";
  std::string precision = "int8";
  int tracking_levels = tracking::kNumLevels;  // from the model folder (tracking_levels_in)
  bool fixed_band_only = false;  // the model folder has mapping_fb.dtq but no mapping_nb.dtq
  std::string frame_log;  // --tracking-only: per-frame quality signals (CSV)
  std::string camera;  // --camera v4l2:/dev/videoN | libcamera[:ID] (cli/camera_source.h)
  double depth_factor = 0;
  bool tracking_only = false;
  double random_width = 0;
  int iterations = tracking::kDefaultPasses;
  int threads = 0;  // --threads: 0 = the cores available
  bool quiet = false;
  std::string on_bad_frame = "skip";  // skip | stop (recorded sequences)
  double max_bad_share = BadFramePolicy{}.max_share;
  // Full loop.
  int nb_iterations = mapping::kDefaultNarrowBandIterations;
  int refine_every = 0;
  int random_labels = 8;
  bool sensor_depth_all = false;
  bool no_sensor_depth = false;
  std::string random_resolution = "full";  // full | half: the random mapping graphs' cost volume
  std::string export_ply;                  // folder of NNNNNN.ply, empty = none
  // New-keyframe rules (tracking-only and full loop; KeyframePolicyOptions' defaults: the paper's).
  tracking::KeyframePolicyOptions policy;
  // Mapping only.
  bool mapping_only = false;
  std::string poses;
  int keyframe_every = 10;
  int mapping_frames = 9;
  int frame_step = 1;
  bool argmin_oracle = false;
};

// Aligned buffers, ms_since, bind_frame_buffers, stamped_pose and CanonicalFrames are shared with
// `deeptam simulate` (cli/sequence_helpers.h).
using Clock = SteadyClock;

std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char b[40];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

int fail(const char* what, const std::string& msg) {
  std::fprintf(stderr, "deeptam run: %s: %s\n", what, msg.c_str());
  return 1;
}

int run_full(const RunOptions& o);

// OUT.model/ARCH.dtq mapped into *file, or (--random-width) ARCH built with random weights into
// *blob (random_labels: the mapping graphs' labels, nullptr to keep the default); parsed into
// *view. Returns 0, or fail()'s 1 after printing the error.
int load_model(const RunOptions& o, const std::string& arch, const int* random_labels,
               const char* no_model_msg, MappedFile* file, quant::ModelBlob* blob, ModelView* view,
               std::string* model_desc) {
  std::string error;
  const void* data = nullptr;
  size_t size = 0;
  if (!o.model.empty()) {
    const std::string path = o.model + "/" + arch + ".dtq";
    if (file->open(path, &error) != Status::kOk) return fail("model", error);
    data = file->data();
    size = file->size();
    *model_desc = o.model;
  } else if (o.random_width > 0) {
    quant::NetConfig cfg;
    cfg.arch = arch;
    cfg.width = o.random_width;
    if (random_labels != nullptr && arch.compare(0, 7, "mapping") == 0) {
      cfg.labels = *random_labels;
      // The cost volume of the canonical input at --random-resolution; the networks at its
      // padded size (160x120 -> 160x128, CostVolumeConfig::net_width/net_height).
      mapping::CostVolumeConfig cv;
      if (o.random_resolution == "half") cv.resolution = mapping::CostVolumeResolution::kHalf;
      cfg.width_px = cv.net_width();
      cfg.height_px = cv.net_height();
    }
    quant::DtqWriter w;
    if (quant::build_network(cfg, quant::random_weights(1), &w, &error) != Status::kOk ||
        blob->assign(w, &error) != Status::kOk) {
      return fail("random model", error);
    }
    data = blob->data();
    size = blob->size();
    *model_desc = "random float32 weights, width " + num(o.random_width);
  } else {
    return fail("model", no_model_msg);
  }
  ErrorInfo err;
  if (ModelView::parse(data, size, view, &err) != Status::kOk) {
    return fail(arch.c_str(), err.message());
  }
  return 0;
}

// DEEPTAM_ISA, then --isa, and --threads into the engine options. Returns 0, or fail()'s 1.
int engine_isa_options(const RunOptions& o, EngineOptions* engine) {
  char why[256] = {0};
  if (isa_options_from_env(engine, why, sizeof why) != Status::kOk) {
    return fail("DEEPTAM_ISA", why);
  }
  if (!o.isa.empty()) {
    Isa isa;
    if (!parse_isa(o.isa.c_str(), &isa)) return fail("--isa", "unknown path '" + o.isa + "'");
    engine->force_isa = true;
    engine->forced = isa;
  }
  std::string error;
  if (!set_engine_threads(o.threads, engine, &error)) return fail("--threads", error);
  return 0;
}

// --frames, --layout, --intrinsics, --depth-factor. Returns 0, or fail()'s 1.
int dataset_options(const RunOptions& o, dataset::DatasetOptions* dopt) {
  std::string error;
  if (!dataset::parse_frame_range(o.frames, &dopt->range, &error)) {
    return fail("--frames", error);
  }
  if (!dataset::parse_layout(o.layout, &dopt->layout)) {
    return fail("--layout", "unknown layout '" + o.layout + "' (auto, tum, 7scenes)");
  }
  dopt->intrinsics_file = o.intrinsics;
  dopt->depth_factor = o.depth_factor;
  dopt->pose_errors_at_read = o.on_bad_frame != "stop";  // a bad pose file: that frame only
  return 0;
}

// The frames of a run: a live camera (--camera) or a recorded sequence (--sequence).
struct FrameInput {
  dataset::DatasetSource dataset;
  std::unique_ptr<capture::FrameSource> camera;
  capture::FrameSource& source() {
    return camera ? *camera : static_cast<capture::FrameSource&>(dataset);
  }
  bool live() const { return camera != nullptr; }
};

// Opens o.camera or o.sequence into *in. Returns 0, or fail()'s 1.
int open_frames(const RunOptions& o, FrameInput* in) {
  dataset::DatasetOptions dopt;
  if (dataset_options(o, &dopt) != 0) return 1;
  if (!o.camera.empty()) {
    std::string error;
    if (open_camera_source(o.camera, o.intrinsics, dopt.range.first, dopt.range.last, &in->camera,
                           &error) != Status::kOk) {
      return fail("camera", error);
    }
  } else if (in->dataset.open(o.sequence, dopt) != Status::kOk) {
    return fail("sequence", in->dataset.last_error());
  }
  return 0;
}

// summary.json for a run's status ("running", "complete", "interrupted", "error: ...").
using SummaryFn = std::function<std::string(const std::string& status)>;

BadFramePolicy bad_frame_policy(const RunOptions& o) {
  BadFramePolicy p;
  p.stop = o.on_bad_frame == "stop";
  p.max_share = o.max_bad_share;
  return p;
}

// Ends a run of any mode: closes trajectory.txt, writes summary.json with the run's status and
// returns the exit code: 0 complete, 128 + the signal when a signal stopped it, 1 after an
// error. An error (`what`: `msg`) is printed here, as one line that also says when summary.json
// could not be updated (a full disk refuses both).
int end_run(RunOutput* out, const SummaryFn& summary, int64_t frames, int sig,
            const std::string& what = "", const std::string& msg = "") {
  std::string error = what.empty() ? "" : what + ": " + msg;
  std::string werr;
  if (out->close(&werr) != Status::kOk && error.empty()) error = "output: " + werr;
  const std::string status = !error.empty() ? "error: " + error
                             : sig != 0     ? "interrupted"
                                            : "complete";
  std::string note;
  if (out->write_summary(summary(status), &werr) != Status::kOk) {
    note = error.empty() ? "" : " (summary.json not updated either)";
    if (error.empty()) error = "output: " + werr;
  }
  if (!error.empty()) {
    std::fprintf(stderr, "deeptam run: %s%s\n", error.c_str(), note.c_str());
    return 1;
  }
  if (sig == 0) return 0;
  return stopped_exit("deeptam run", "after " + std::to_string(frames) +
                                         " frames; wrote what was done and " + out->dir() +
                                         "/summary.json (status interrupted)");
}

// How a run of any mode ends once its output folder is open: start() writes summary.json
// "running"; error() closes the progress line and ends the run with that error; finish() ends it
// after its loop (complete, or interrupted by a signal). Each returns the exit code (end_run).
struct RunEnd {
  RunOutput* out;
  const SummaryFn* summary;
  const int64_t* frames;
  bool progress_line;
  int error(const char* what, const std::string& msg) const {
    if (progress_line) std::fprintf(stderr, "\n");
    return end_run(out, *summary, *frames, 0, what, msg);
  }
  int finish() const { return end_run(out, *summary, *frames, stop_signal()); }
  int start() const {
    std::string e;
    return out->write_summary((*summary)("running"), &e) == Status::kOk ? 0 : error("output", e);
  }
};

int run_mapping_only(const RunOptions& o);

int run_sequence(RunOptions o) {
  install_stop_handler();  // SIGINT / SIGTERM: finish the frame, write everything, exit 130 / 143
  // --model NAME|DIR (default: the shipped deeptam-edge) -> a folder of .dtq files.
  if (o.random_width > 0 && !o.model.empty()) return fail("--random-width", "excludes --model");
  if (o.random_width <= 0 && !o.argmin_oracle) {
    std::string dir, error;
    if (!resolve_model_dir(o.model.empty() ? kDefaultModelName : o.model, o.precision, &dir,
                           &error)) {
      return fail("model", error);
    }
    o.model = dir;
    o.tracking_levels = tracking_levels_in(dir);
    if (o.tracking_levels == 0 && !o.mapping_only) {
      return fail("model", dir + " has no tracking1.dtq");
    }
    if (fixed_band_only_in(dir)) {
      o.fixed_band_only = true;
      if (o.nb_iterations != 0 && !o.quiet) {
        std::fprintf(stderr, "deeptam run: %s has no narrow-band networks: fixed band only "
                             "(--nb-iterations 0)\n", dir.c_str());
      }
      o.nb_iterations = 0;
    }
  }
  if (o.on_bad_frame != "skip" && o.on_bad_frame != "stop") {
    return fail("--on-bad-frame", "'" + o.on_bad_frame + "' is not skip or stop");
  }
  if (o.random_resolution != "full" && o.random_resolution != "half") {
    return fail("--random-resolution", "'" + o.random_resolution + "' is not full or half");
  }
  if (o.mapping_only) {
    if (o.tracking_only) return fail("--mapping-only", "excludes --tracking-only");
    if (!o.camera.empty()) return fail("--mapping-only", "needs --sequence (ground-truth poses)");
    return run_mapping_only(o);
  }
  if (!o.tracking_only) return run_full(o);
  // ---- models ----
  ModelView models[tracking::kNumLevels];
  MappedFile files[tracking::kNumLevels];
  quant::ModelBlob blobs[tracking::kNumLevels];
  std::string model_desc;
  for (int l = 0; l < o.tracking_levels; ++l) {
    const std::string arch = "tracking" + std::to_string(l + 1);
    if (load_model(o, arch, nullptr,
                   "give --model DIR (tracking1.dtq, tracking2.dtq, tracking3.dtq) or "
                   "--random-width W",
                   &files[l], &blobs[l], &models[l], &model_desc) != 0) {
      return 1;
    }
  }
  // ---- engine options ----
  tracking::TrackerOptions topt;
  topt.iterations = o.iterations;
  topt.levels = o.tracking_levels;
  if (engine_isa_options(o, &topt.engine) != 0) return 1;
  const KernelTable& kernels = default_kernels();
  size_t arena_bytes = 0;
  ErrorInfo err;
  if (tracking::Tracker::required_arena_bytes(models, kernels, kernels.runnable, topt,
                                              &arena_bytes, &err) != Status::kOk) {
    return fail("model", err.message());
  }
  auto arena = aligned_array<uint8_t>(arena_bytes);
  tracking::Tracker tracker;
  if (tracker.init(models, kernels, ByteSpan{arena.get(), arena_bytes}, topt) != Status::kOk) {
    return fail("tracker", tracker.last_error().message());
  }
  // ---- sequence ----
  std::string error;
  FrameInput input;
  if (open_frames(o, &input) != 0) return 1;
  capture::FrameSource& src = input.source();
  const capture::SourceInfo& info = src.info();
  const geometry::CameraCalibration cam = capture::camera_calibration(info.calibration);
  const int W = topt.width, H = topt.height;
  CanonicalFrames canon;
  canon.tool = "deeptam run";
  if (canon.init(cam, topt.intrinsics, W, H) != 0) return 1;
  if (canon.plan.needs_padding) {
    std::fprintf(stderr, "deeptam run: warning: the canonical crop leaves the image; the border "
                         "is padded (grey / invalid depth)\n");
  }
  auto src_rgb = aligned_array<uint8_t>(info.rgb_bytes());
  auto src_depth = aligned_array<float>(info.depth_elements());

  RunOutput out;
  if (!out.open(o.out, /*trajectory=*/true, /*keyframes=*/false)) return 1;
  tracking::SequenceTracker seq;
  tracking::SequenceOptions sopt;
  sopt.policy = o.policy;
  bool init_pose_set = false;
  if (seq.init(&tracker, sopt) != Status::kOk) return fail("tracker", "sequence init failed");

  io::LineAppender frame_log;
  if (!o.frame_log.empty()) {
    std::string head =
        "frame,timestamp,tracked,new_keyframe,failed,failure_reasons,quality,"
        "translation_spread_m,rotation_spread_rad,rendered_pixels,key_valid_pixels";
    // Every level's spread (0 for levels the model lacks): the quality signal's raw inputs.
    for (int32_t l = 1; l <= tracking::kNumLevels; ++l) {
      head += ",translation_spread_m_l" + std::to_string(l) + ",rotation_spread_rad_l" +
              std::to_string(l);
    }
    if (frame_log.open(o.frame_log, &error) != Status::kOk ||
        frame_log.append(head + "\n", &error) != Status::kOk) {
      return fail("--frame-log", error);
    }
  }
  int64_t frames = 0, tracked = 0, failures = 0, skipped_kf = 0;
  double t_read = 0, t_resample = 0, t_track = 0;
  double quality_sum = 0;
  const Clock::time_point t_start = Clock::now();
  capture::Frame frame;
  bind_frame_buffers(info, src_rgb.get(), src_depth.get(), &frame);
  const int64_t total = info.frame_count;
  BadFrames bad(bad_frame_policy(o), total, !o.quiet);
  const SummaryFn summary = [&](const std::string& status) {
    const double wall_s = ms_since(t_start) / 1000.0;
    const double n = frames > 0 ? static_cast<double>(frames) : 1.0;
    std::string kn;
    for (int l = 1; l <= tracking::kNumLevels; ++l) {
      const Engine* e = tracker.engine(l);
      kn += (l > 1 ? ", " : "") +
            json_string(e != nullptr && e->num_ops() > 0 ? e->kernel_name(0) : "");
    }
    std::string js = "{\n" + summary_status_fields(status, frames, bad);
    js += "  \"sequence\": " + json_string(o.sequence) + ",\n";
    js += "  \"frames_range\": " + json_string(o.frames) + ",\n";
    js += "  \"mode\": \"tracking-only\",\n";
    js += "  \"model\": " + json_string(model_desc) + ",\n";
    js += "  \"tracking_levels\": " + std::to_string(o.tracking_levels) + ",\n";
    js += "  \"frames\": " + std::to_string(frames) + ",\n";
    js += "  \"tracked\": " + std::to_string(tracked) + ",\n";
    js += "  \"keyframes\": " + std::to_string(seq.keyframes()) + ",\n";
    js += "  \"keyframes_skipped_no_depth\": " + std::to_string(skipped_kf) + ",\n";
    js += "  \"failures_flagged\": " + std::to_string(failures) + ",\n";
    js += "  \"mean_quality\": " +
          num(tracked > 0 ? quality_sum / static_cast<double>(tracked) : 0) + ",\n";
    js += "  \"fps\": " + num(wall_s > 0 ? static_cast<double>(frames) / wall_s : 0) + ",\n";
    js += "  \"ms_per_frame\": {\"read\": " + num(t_read / n) + ", \"resample\": " +
          num(t_resample / n) + ", \"track\": " + num(t_track / n) + ", \"total\": " +
          num(wall_s * 1000.0 / n) + "},\n";
    js += "  \"arena_bytes\": " + std::to_string(arena_bytes) + ",\n";
    js += "  \"iterations\": " + std::to_string(o.iterations) + ",\n";
    js += "  \"keyframe_distance_m\": " + num(o.policy.distance_threshold_m) + ",\n";
    js += "  \"keyframe_angle_deg\": " + num(o.policy.angle_threshold_deg) + ",\n";
    js += "  \"first_op_kernels\": [" + kn + "]\n";
    return js + "}\n";
  };
  const RunEnd end{&out, &summary, &frames, !o.quiet};
  if (const int rc = end.start()) return rc;
  for (;;) {
    if (stop_signal() != 0) break;
    Clock::time_point t0 = Clock::now();
    if (src.next(&frame) != Status::kOk) {
      // A live camera ends the run (unplugged, stalled); a recording skips the bad frame.
      if (input.live() || !bad.skip(src.last_error(), &error)) {
        return end.error("sequence", input.live() ? src.last_error() : error);
      }
      continue;
    }
    if (frame.end_of_stream) break;
    t_read += ms_since(t0);
    t0 = Clock::now();
    const float* key_depth = nullptr;
    if (canon.resample(frame, true, &key_depth) != 0) {
      return end.error("sequence", "frame " + std::to_string(frame.index) + " cannot be resampled");
    }
    t_resample += ms_since(t0);
    if (!seq.initialised() && !init_pose_set && frame.has_pose) {
      // The trajectory starts in the ground-truth frame (the reference example's init_pose).
      sopt.init_pose.R = frame.T_w2c.linear();
      sopt.init_pose.t = frame.T_w2c.translation();
      if (seq.init(&tracker, sopt) != Status::kOk) return end.error("tracker", "init failed");
      init_pose_set = true;
    }
    t0 = Clock::now();
    tracking::FrameResult fr;
    const geometry::ImageRef im{canon.rgb.data(), geometry::ImageFormat::kRgbU8Hwc, W, H};
    if (seq.feed_frame(im, key_depth, &fr) != Status::kOk) {
      return end.error("track", tracker.last_error().message());
    }
    t_track += ms_since(t0);
    ++frames;
    if (fr.tracked) {
      ++tracked;
      quality_sum += fr.track.quality;
      if (fr.track.failed) ++failures;
    }
    if (fr.keyframe_skipped_no_depth) ++skipped_kf;
    if (out.append_pose(stamped_pose(frame.timestamp, fr.world_to_camera), &error) !=
        Status::kOk) {
      return end.error("output", error);
    }
    if (frame_log.is_open()) {
      const tracking::LevelResult& last = fr.track.levels[o.tracking_levels - 1];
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
        std::snprintf(line, sizeof line, ",%.9g,%.9g", l.translation_spread_m,
                      l.rotation_spread_rad);
        row += line;
      }
      if (frame_log.append(row + "\n", &error) != Status::kOk) {
        return end.error("--frame-log", error);
      }
    }
    if (!o.quiet) {
      const double el = ms_since(t_start) / 1000.0;
      std::fprintf(stderr, "\rframe %lld/%lld  %.1f fps  keyframes %d  failures %lld  q %.3f   ",
                   static_cast<long long>(frames), static_cast<long long>(total),
                   el > 0 ? static_cast<double>(frames) / el : 0.0, seq.keyframes(),
                   static_cast<long long>(failures), fr.tracked ? fr.track.quality : 1.0);
    }
  }
  if (!o.quiet) std::fprintf(stderr, "\n");
  if (frame_log.close(&error) != Status::kOk) return end.error("--frame-log", error);
  const int rc = end.finish();
  if (rc != 0) return rc;
  const double wall_s = ms_since(t_start) / 1000.0;
  std::printf("%lld frames, %d keyframes, %lld flagged failures, %.1f fps; wrote %s/trajectory.txt "
              "and summary.json\n",
              static_cast<long long>(frames), seq.keyframes(), static_cast<long long>(failures),
              wall_s > 0 ? static_cast<double>(frames) / wall_s : 0.0, o.out.c_str());
  return 0;
}

// ---- full loop (lib/system) -------------------------------------------------------------------

int meta_int(const ModelView& m, const char* key, int fallback) {
  const char* v = m.meta(key);
  return v != nullptr ? std::atoi(v) : fallback;
}

// Inverse depth (m⁻¹) → u16 millimetres; 0 for invalid and for depth beyond 65.535 m.
uint16_t inverse_depth_to_mm(float inv) {
  if (!(inv > 0) || !std::isfinite(inv)) return 0;
  const double mm = 1000.0 / static_cast<double>(inv);
  if (!(mm >= 0.5) || mm > 65535.0) return 0;
  return static_cast<uint16_t>(std::lround(mm));
}

// A jet-like colour map of inverse depth over [0, max]: near = red, far = blue, invalid = black.
void colour_map(const float* inv, size_t n, std::vector<uint8_t>* rgb) {
  float hi = 0;
  for (size_t i = 0; i < n; ++i) {
    if (std::isfinite(inv[i]) && inv[i] > hi) hi = inv[i];
  }
  if (hi <= 0) hi = 1;
  rgb->assign(n * 3, 0);
  for (size_t i = 0; i < n; ++i) {
    if (!(inv[i] > 0) || !std::isfinite(inv[i])) continue;
    const double v = std::min(1.0, static_cast<double>(inv[i] / hi));
    const double r = std::clamp(1.5 - std::fabs(4.0 * v - 3.0), 0.0, 1.0);
    const double g = std::clamp(1.5 - std::fabs(4.0 * v - 2.0), 0.0, 1.0);
    const double b = std::clamp(1.5 - std::fabs(4.0 * v - 1.0), 0.0, 1.0);
    (*rgb)[3 * i] = static_cast<uint8_t>(255 * r);
    (*rgb)[3 * i + 1] = static_cast<uint8_t>(255 * g);
    (*rgb)[3 * i + 2] = static_cast<uint8_t>(255 * b);
  }
}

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

// Labels and cost-volume resolution of a W×H input from the fixed-band model's metadata: half
// when its resolution is the half-resolution cost volume's network size (160x128 at 320x240).
void cost_volume_from_model(const ModelView& fb, int W, int H, mapping::CostVolumeConfig* cv) {
  cv->labels = meta_int(fb, "labels", 32);
  cv->width = W;
  cv->height = H;
  const char* res = fb.meta("resolution");
  int mw = 0, mh = 0;
  if (res != nullptr) std::sscanf(res, "%dx%d", &mw, &mh);
  mapping::CostVolumeConfig half = *cv;
  half.resolution = mapping::CostVolumeResolution::kHalf;
  cv->resolution = (mw == half.net_width() && mh == half.net_height())
                       ? mapping::CostVolumeResolution::kHalf
                       : mapping::CostVolumeResolution::kFull;
}

// Writes keyframe `frame_index`'s outputs, each file atomically: KF_DIR/NNNNNN.depth.png (u16
// mm), NNNNNN.preview.png and, with --export-ply, PLY_DIR/NNNNNN.ply. inv: W×H inverse depth,
// rgb: W×H×3, its pose. False with "PATH: reason" in *error.
bool write_keyframe(const RunOptions& o, const std::string& kf_dir, int64_t frame_index,
                    const float* inv, const uint8_t* rgb, const geometry::Se3& world_to_camera,
                    const geometry::NormalizedIntrinsics& k, int W, int H, std::string* error) {
  const size_t P = static_cast<size_t>(W) * static_cast<size_t>(H);
  std::vector<uint16_t> mm(P);
  std::vector<uint8_t> preview;
  for (size_t i = 0; i < P; ++i) mm[i] = inverse_depth_to_mm(inv[i]);
  char name[64];
  std::snprintf(name, sizeof name, "/%06lld", static_cast<long long>(frame_index));
  if (synthetic::write_png_gray16((kf_dir + name + ".depth.png").c_str(), mm.data(), W, H, 3,
                                  error) != Status::kOk) {
    return false;
  }
  colour_map(inv, P, &preview);
  if (synthetic::write_png_rgb8((kf_dir + name + ".preview.png").c_str(), preview.data(), W, H,
                                3, error) != Status::kOk) {
    return false;
  }
  if (o.export_ply.empty()) return true;
  // The PNG's validity: depth up to 65.535 m.
  std::vector<mapping::ColouredPoint> pts(P);
  size_t n = 0;
  if (mapping::keyframe_point_cloud(inv, rgb, W, H, k, world_to_camera, 65.535f, pts.data(),
                                    pts.size(), &n) != Status::kOk) {
    *error = "point cloud of keyframe " + std::to_string(frame_index) + " failed";
    return false;
  }
  std::vector<uint8_t> buf(mapping::ply_bytes(n));
  size_t bytes = 0;
  if (mapping::write_ply(pts.data(), n, buf.data(), buf.size(), &bytes) != Status::kOk) {
    *error = "PLY serialization of keyframe " + std::to_string(frame_index) + " failed";
    return false;
  }
  return io::write_file_atomic(o.export_ply + name + ".ply", buf.data(), bytes, error) ==
         Status::kOk;
}

int run_full(const RunOptions& o) {
  static const char* const kArch[6] = {"tracking1", "tracking2", "tracking3",
                                       "mapping_fb", "mapping_nb", "mapping_refine"};
  ModelView views[6];
  MappedFile files[6];
  quant::ModelBlob blobs[6];
  std::string model_desc;
  for (int i = 0; i < 6; ++i) {
    if (i < 3 && i >= o.tracking_levels) continue;  // a coarse tracking model
    if (i > 3 && o.fixed_band_only) continue;
    if (load_model(o, kArch[i], &o.random_labels,
                   "give --model DIR (tracking1.dtq tracking2.dtq tracking3.dtq "
                   "mapping_fb.dtq mapping_nb.dtq mapping_refine.dtq) or --random-width W",
                   &files[i], &blobs[i], &views[i], &model_desc) != 0) {
      return 1;
    }
  }
  system::SystemOptions sopt;
  sopt.policy = o.policy;
  sopt.tracker.iterations = o.iterations;
  sopt.tracker.levels = o.tracking_levels;
  if (engine_isa_options(o, &sopt.tracker.engine) != 0) return 1;
  sopt.mapper.engine = sopt.tracker.engine;
  // Labels and resolution from the fixed-band model.
  cost_volume_from_model(views[3], sopt.tracker.width, sopt.tracker.height,
                         &sopt.mapper.cost_volume);
  sopt.mapper.cost_volume.frames = mapping::kReferenceKeepFrames;
  sopt.nb_iterations = o.nb_iterations;
  sopt.mapper.fixed_band_only = o.fixed_band_only;
  sopt.refine_every = o.refine_every;
  sopt.sensor_depth_for_all_keyframes = o.sensor_depth_all;
  const KernelTable& kernels = default_kernels();
  size_t arena_bytes = 0;
  ErrorInfo err;
  // init_pose is set once the first frame's ground truth is known (before init below).
  // ---- sequence or camera ----
  FrameInput input;
  if (open_frames(o, &input) != 0) return 1;
  capture::FrameSource& src = input.source();
  const capture::SourceInfo& info = src.info();
  const geometry::CameraCalibration cam = capture::camera_calibration(info.calibration);
  const int W = sopt.tracker.width, H = sopt.tracker.height;
  CanonicalFrames canon;
  canon.tool = "deeptam run";
  if (canon.init(cam, sopt.tracker.intrinsics, W, H) != 0) return 1;
  auto src_rgb = aligned_array<uint8_t>(info.rgb_bytes());
  auto src_depth = aligned_array<float>(info.depth_elements());
  RunOutput out;
  if (!out.open(o.out, /*trajectory=*/true, /*keyframes=*/true) ||
      (!o.export_ply.empty() && !make_output_dir("deeptam run", o.export_ply))) {
    return 1;
  }
  const std::string& kf_dir = out.keyframe_dir();

  std::unique_ptr<system::DeepTamSystem> sys(new system::DeepTamSystem);
  std::unique_ptr<uint8_t, AlignedFree> arena;
  bool initialised = false;
  std::vector<int64_t> frame_index;  // system frame number → rgb.txt index
  std::vector<double> frame_time;
  std::vector<double> frame_wall_ms;  // feed_frame's wall time per frame (mapping included)
  std::vector<KeyframeEntry> keyframes;
  int64_t frames = 0, failures = 0, retracked = 0, lost = 0;
  double t_read = 0, t_resample = 0, t_system = 0, t_map_total = 0;
  int64_t mappings = 0;
  const Clock::time_point t_start = Clock::now();
  capture::Frame frame;
  bind_frame_buffers(info, src_rgb.get(), src_depth.get(), &frame);
  const int64_t total = info.frame_count;
  BadFrames bad(bad_frame_policy(o), total, !o.quiet);
  std::string error;
  const SummaryFn summary = [&](const std::string& status) {
    const double wall_s = ms_since(t_start) / 1000.0;
    const double n = frames > 0 ? static_cast<double>(frames) : 1.0;
    std::string js = "{\n" + summary_status_fields(status, frames, bad);
    js += "  \"sequence\": " + json_string(o.sequence) + ",\n";
    js += "  \"frames_range\": " + json_string(o.frames) + ",\n";
    js += "  \"mode\": \"tracking-and-mapping\",\n";
    js += "  \"model\": " + json_string(model_desc) + ",\n";
    js += "  \"labels\": " + std::to_string(sopt.mapper.cost_volume.labels) + ",\n";
    js += std::string("  \"cost_volume_resolution\": ") +
          (sopt.mapper.cost_volume.resolution == mapping::CostVolumeResolution::kHalf
               ? "\"half\""
               : "\"full\"") +
          ",\n";
    js += "  \"nb_iterations\": " + std::to_string(sopt.nb_iterations) + ",\n";
    js += "  \"refine_every\": " + std::to_string(sopt.refine_every) + ",\n";
    js += "  \"frames\": " + std::to_string(frames) + ",\n";
    js += "  \"keyframes_created\": " + std::to_string(initialised ? sys->keyframes() : 0) +
          ",\n";
    js += "  \"failures_flagged\": " + std::to_string(failures) + ",\n";
    js += "  \"retracked\": " + std::to_string(retracked) + ",\n";
    js += "  \"lost\": " + std::to_string(lost) + ",\n";
    js += "  \"mappings\": " + std::to_string(mappings) + ",\n";
    js += "  \"fps\": " + num(wall_s > 0 ? static_cast<double>(frames) / wall_s : 0) + ",\n";
    js += "  \"ms_per_frame\": {\"read\": " + num(t_read / n) + ", \"resample\": " +
          num(t_resample / n) + ", \"system\": " + num(t_system / n) + ", \"total\": " +
          num(wall_s * 1000.0 / n) + "},\n";
    js += "  \"ms_per_mapping_frame\": " +
          num(mappings > 0 ? t_map_total / static_cast<double>(mappings) : 0) + ",\n";
    js += "  \"arena_bytes\": " + std::to_string(arena_bytes) + ",\n";
    // Wall time of DeepTamSystem::feed_frame: tracking frames (no mapping in them) and the
    // frames that mapped a keyframe (its tracking included), then every frame in order.
    double track_ms = 0;
    for (double v : frame_wall_ms) track_ms += v;
    track_ms -= t_map_total;
    const int64_t track_frames = frames - mappings;
    js += "  \"threads\": " + std::to_string(sopt.tracker.engine.threads) + ",\n";
    js += "  \"wall_ms_per_tracking_frame\": " +
          num(track_frames > 0 ? track_ms / static_cast<double>(track_frames) : 0) + ",\n";
    js += "  \"wall_ms_per_keyframe_mapping\": " +
          num(mappings > 0 ? t_map_total / static_cast<double>(mappings) : 0) + ",\n";
    js += "  \"frame_wall_ms\": [";
    for (size_t i = 0; i < frame_wall_ms.size(); ++i) {
      js += (i ? ", " : "") + num(frame_wall_ms[i]);
    }
    js += "],\n";
    js += "  \"keyframes\": [";
    for (size_t i = 0; i < keyframes.size(); ++i) {
      const KeyframeEntry& k = keyframes[i];
      js += std::string(i ? ",\n" : "\n") + "    {\"id\": " + std::to_string(k.id) +
            ", \"frame_index\": " + std::to_string(k.frame_index) + ", \"timestamp\": " +
            num(k.timestamp) + ", \"depth_source\": " + json_string(k.source) +
            ", \"mappings\": " + std::to_string(k.mappings) + ", \"mapper_frames\": " +
            std::to_string(k.mapper_frames) + ", \"last_mapping_frame_ms\": " + num(k.map_ms) +
            ", \"mapping_wall_ms\": " + num(k.map_ms_total) + "}";
    }
    return js + "\n  ]\n}\n";
  };
  const RunEnd end{&out, &summary, &frames, !o.quiet};
  if (const int rc = end.start()) return rc;
  for (;;) {
    if (stop_signal() != 0) break;
    Clock::time_point t0 = Clock::now();
    if (src.next(&frame) != Status::kOk) {
      // A live camera ends the run (unplugged, stalled); a recording skips the bad frame.
      if (input.live() || !bad.skip(src.last_error(), &error)) {
        return end.error("sequence", input.live() ? src.last_error() : error);
      }
      continue;
    }
    if (frame.end_of_stream) break;
    t_read += ms_since(t0);
    if (!initialised) {
      if (frame.has_pose) {
        sopt.init_pose.R = frame.T_w2c.linear();
        sopt.init_pose.t = frame.T_w2c.translation();
      }
      if (system::DeepTamSystem::required_arena_bytes(views, views + 3, kernels, kernels.runnable,
                                                      sopt, &arena_bytes, &err) != Status::kOk) {
        return end.error("model", err.message());
      }
      arena = aligned_array<uint8_t>(arena_bytes);
      if (sys->init(views, views + 3, kernels, ByteSpan{arena.get(), arena_bytes}, sopt) !=
          Status::kOk) {
        return end.error("system", sys->last_error().message());
      }
      initialised = true;
    }
    t0 = Clock::now();
    const float* sensor = nullptr;
    if (canon.resample(frame, !o.no_sensor_depth, &sensor) != 0) {
      return end.error("sequence", "frame " + std::to_string(frame.index) + " cannot be resampled");
    }
    t_resample += ms_since(t0);
    frame_index.push_back(frame.index);
    frame_time.push_back(frame.timestamp);
    t0 = Clock::now();
    system::SystemFrameResult fr;
    if (sys->feed_frame(canon.rgb.data(), sensor, &fr) != Status::kOk) {
      return end.error("system", sys->last_error().message());
    }
    const double ms = ms_since(t0);
    t_system += ms;
    frame_wall_ms.push_back(ms);
    ++frames;
    failures += fr.tracking_failed;
    retracked += fr.retracked;
    lost += fr.lost;
    if (fr.keyframe_mapped) {
      ++mappings;
      t_map_total += ms;
    }
    if (fr.new_keyframe || fr.keyframe_mapped) {
      // Write (or rewrite) the active keyframe's depth at the tracker / network resolution.
      const size_t kfn = static_cast<size_t>(fr.keyframe_frame);
      KeyframeEntry* e = nullptr;
      for (KeyframeEntry& k : keyframes) {
        if (k.id == fr.keyframe_id) e = &k;
      }
      if (e == nullptr) {
        keyframes.push_back(KeyframeEntry{});
        e = &keyframes.back();
        e->id = fr.keyframe_id;
        e->frame_index = frame_index[kfn];
        e->timestamp = frame_time[kfn];
      }
      e->source = system::keyframe_depth_source_name(fr.depth_source);
      if (fr.keyframe_mapped) {
        ++e->mappings;
        e->map_ms = ms;
        e->map_ms_total += ms;
        e->mapper_frames = fr.mapper_frames;
      }
      if (!write_keyframe(o, kf_dir, e->frame_index, sys->keyframe_depth(),
                          sys->keyframe_image(), sys->keyframe_pose(), sopt.tracker.intrinsics, W,
                          H, &error)) {
        return end.error("output", error);
      }
    }
    if (out.append_pose(stamped_pose(frame.timestamp, fr.world_to_camera), &error) !=
        Status::kOk) {
      return end.error("output", error);
    }
    if (!o.quiet) {
      const double el = ms_since(t_start) / 1000.0;
      std::fprintf(stderr, "\rframe %lld/%lld  %.2f fps  %s  keyframes %d  failed %lld  lost %lld   ",
                   static_cast<long long>(frames), static_cast<long long>(total),
                   el > 0 ? static_cast<double>(frames) / el : 0.0,
                   system::system_state_name(fr.state), fr.keyframes,
                   static_cast<long long>(failures), static_cast<long long>(lost));
    }
  }
  if (!o.quiet) std::fprintf(stderr, "\n");
  const int rc = end.finish();
  if (rc != 0) return rc;
  const double wall_s = ms_since(t_start) / 1000.0;
  std::printf("%lld frames, %d keyframes (%lld mappings), %lld flagged failures, %lld re-tracked, "
              "%lld lost; %.2f fps; wrote %s/trajectory.txt, summary.json, keyframes/\n",
              static_cast<long long>(frames), initialised ? sys->keyframes() : 0,
              static_cast<long long>(mappings), static_cast<long long>(failures),
              static_cast<long long>(retracked), static_cast<long long>(lost),
              wall_s > 0 ? static_cast<double>(frames) / wall_s : 0.0, o.out.c_str());
  return 0;
}

// ---- mapping only (--mapping-only --poses gt) -------------------------------------------------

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

int run_mapping_only(const RunOptions& o) {
  if (o.poses != "gt") {
    return fail("--poses", o.poses.empty()
                               ? "--mapping-only needs --poses gt (the sequence's ground truth)"
                               : "'" + o.poses + "' is not supported (only gt)");
  }
  if (o.keyframe_every < 1) return fail("--keyframe-every", "must be >= 1");
  if (o.mapping_frames < 1 || o.mapping_frames > mapping::kReferenceKeepFrames) {
    return fail("--mapping-frames", "must be in 1.." + std::to_string(mapping::kReferenceKeepFrames));
  }
  if (o.frame_step < 1) return fail("--frame-step", "must be >= 1");
  const int W = geometry::kCanonicalWidth, H = geometry::kCanonicalHeight;
  // ---- models (or the oracle) ----
  static const char* const kArch[3] = {"mapping_fb", "mapping_nb", "mapping_refine"};
  ModelView views[3];
  MappedFile files[3];
  quant::ModelBlob blobs[3];
  std::string model_desc;
  mapping::MapperOptions mopt;
  mopt.cost_volume.frames = mapping::kReferenceKeepFrames;
  if (engine_isa_options(o, &mopt.engine) != 0) return 1;
  if (o.argmin_oracle) {
    if (!o.model.empty()) return fail("--argmin-oracle", "excludes --model");
    model_desc = "argmin oracle (no networks)";
    mopt.cost_volume.labels = o.random_labels;
    mopt.cost_volume.resolution = o.random_resolution == "half"
                                      ? mapping::CostVolumeResolution::kHalf
                                      : mapping::CostVolumeResolution::kFull;
  } else {
    mopt.fixed_band_only = o.fixed_band_only;
    for (int i = 0; i < (o.fixed_band_only ? 1 : 3); ++i) {
      if (load_model(o, kArch[i], &o.random_labels,
                     "give --model DIR (mapping_fb.dtq mapping_nb.dtq mapping_refine.dtq), "
                     "--random-width W or --argmin-oracle",
                     &files[i], &blobs[i], &views[i], &model_desc) != 0) {
        return 1;
      }
    }
    cost_volume_from_model(views[0], W, H, &mopt.cost_volume);
  }
  // ---- sequence: every frame in range, canonical, with its ground-truth pose ----
  FrameInput input;
  if (open_frames(o, &input) != 0) return 1;
  capture::FrameSource& src = input.source();
  const capture::SourceInfo& info = src.info();
  CanonicalFrames canon;
  canon.tool = "deeptam run";
  if (canon.init(capture::camera_calibration(info.calibration), mopt.intrinsics, W, H) != 0) return 1;
  auto src_rgb = aligned_array<uint8_t>(info.rgb_bytes());
  auto src_depth = aligned_array<float>(info.depth_elements());
  capture::Frame frame;
  bind_frame_buffers(info, src_rgb.get(), src_depth.get(), &frame);
  std::vector<std::vector<uint8_t>> images;
  std::vector<geometry::Se3> poses;
  std::vector<int64_t> index;
  std::vector<double> stamp;
  BadFrames bad(bad_frame_policy(o), info.frame_count, /*progress_line=*/false);
  std::string error;
  for (;;) {
    if (stop_signal() != 0) {
      return stopped_exit("deeptam run", "while reading the sequence; nothing was mapped");
    }
    if (src.next(&frame) != Status::kOk) {
      if (!bad.skip(src.last_error(), &error)) return fail("sequence", error);
      continue;
    }
    if (frame.end_of_stream) break;
    if (!frame.has_pose) {
      // Ground truth is this mode's input: a frame without it does not fit.
      const std::string why = "frame " + std::to_string(frame.index) +
                              " has no ground-truth pose in the sequence";
      if (!bad.skip(why, &error)) return fail("--poses gt", error);
      continue;
    }
    const float* unused = nullptr;
    if (canon.resample(frame, false, &unused) != 0) return 1;
    images.push_back(canon.rgb);
    geometry::Se3 T;
    T.R = frame.T_w2c.linear();
    T.t = frame.T_w2c.translation();
    poses.push_back(T);
    index.push_back(frame.index);
    stamp.push_back(frame.timestamp);
  }
  if (images.size() < 2) return fail("sequence", "needs at least 2 frames in range");
  // ---- mapper ----
  size_t arena_bytes = 0;
  ErrorInfo err;
  ArgminOracle oracle;
  const KernelTable& kernels = default_kernels();
  const Status rs = o.argmin_oracle
                        ? mapping::Mapper::required_arena_bytes(mopt, &arena_bytes, &err)
                        : mapping::Mapper::required_arena_bytes(views, kernels, kernels.runnable,
                                                                mopt, &arena_bytes, &err);
  if (rs != Status::kOk) return fail("model", err.message());
  auto arena = aligned_array<uint8_t>(arena_bytes);
  std::unique_ptr<mapping::Mapper> mapper(new mapping::Mapper);
  const ByteSpan span{arena.get(), arena_bytes};
  const Status is = o.argmin_oracle ? mapper->init(&oracle, span, mopt)
                                    : mapper->init(views, kernels, span, mopt);
  if (is != Status::kOk) return fail("mapper", mapper->last_error().message());
  RunOutput out;
  if (!out.open(o.out, /*trajectory=*/false, /*keyframes=*/true) ||
      (!o.export_ply.empty() && !make_output_dir("deeptam run", o.export_ply))) {
    return 1;
  }
  // ---- keyframes: every K-th frame, mapped from the M frames after it (step S) ----
  const int32_t w = mapper->depth_width(), h = mapper->depth_height();
  std::vector<float> d(static_cast<size_t>(w) * static_cast<size_t>(h));
  std::vector<float> full(static_cast<size_t>(W) * static_cast<size_t>(H));
  const size_t n = images.size();
  const auto step = static_cast<size_t>(o.frame_step);  // >= 1, checked above
  std::string kjs;
  int keyframes = 0;
  double ms_total = 0;
  const mapping::CostVolumeConfig& cv = mopt.cost_volume;
  const SummaryFn summary = [&](const std::string& status) {
    std::string js = "{\n" + summary_status_fields(status, static_cast<int64_t>(n), bad);
    js += "  \"sequence\": " + json_string(o.sequence) + ",\n";
    js += "  \"frames_range\": " + json_string(o.frames) + ",\n";
    js += "  \"mode\": \"mapping-only\",\n";
    js += "  \"poses\": \"gt\",\n";
    js += "  \"model\": " + json_string(model_desc) + ",\n";
    js += "  \"labels\": " + std::to_string(cv.labels) + ",\n";
    js += std::string("  \"cost_volume_resolution\": ") +
          (cv.resolution == mapping::CostVolumeResolution::kHalf ? "\"half\"" : "\"full\"") +
          ",\n";
    js += "  \"nb_iterations\": " + std::to_string(o.nb_iterations) + ",\n";
    js += "  \"keyframe_every\": " + std::to_string(o.keyframe_every) + ",\n";
    js += "  \"mapping_frames\": " + std::to_string(o.mapping_frames) + ",\n";
    js += "  \"frame_step\": " + std::to_string(o.frame_step) + ",\n";
    js += "  \"frames\": " + std::to_string(n) + ",\n";
    js += "  \"arena_bytes\": " + std::to_string(arena_bytes) + ",\n";
    js += "  \"ms_per_keyframe\": " + num(keyframes > 0 ? ms_total / keyframes : 0) + ",\n";
    return js + "  \"keyframes\": [" + kjs + "\n  ]\n}\n";
  };
  const int64_t frames_done = static_cast<int64_t>(n);
  const RunEnd end{&out, &summary, &frames_done, !o.quiet};
  if (const int rc = end.start()) return rc;
  for (size_t k = 0; k + step < n; k += static_cast<size_t>(o.keyframe_every)) {
    if (stop_signal() != 0) break;
    mapper->clear();
    if (mapper->set_keyframe(images[k].data(), poses[k]) != Status::kOk) {
      return end.error("mapper", mapper->last_error().message());
    }
    size_t used = 0;
    for (int j = 1; j <= o.mapping_frames; ++j) {
      const size_t f = k + static_cast<size_t>(j) * step;
      if (f >= n) break;
      if (mapper->add_frame(images[f].data(), poses[f]) != Status::kOk) {
        return end.error("mapper", mapper->last_error().message());
      }
      ++used;
    }
    const Clock::time_point t0 = Clock::now();
    if (mapper->compute_depth(o.nb_iterations, d.data()) != Status::kOk) {
      return end.error("mapper", mapper->last_error().message());
    }
    const double ms = ms_since(t0);
    ms_total += ms;
    // Half resolution: nearest 2x upsampling to the 320x240 output grid (as lib/system does).
    for (int y = 0; y < H; ++y) {
      const int sy = std::min(h - 1, y * h / H);
      for (int x = 0; x < W; ++x) {
        const int sx = std::min(w - 1, x * w / W);
        full[static_cast<size_t>(y) * static_cast<size_t>(W) + static_cast<size_t>(x)] =
            d[static_cast<size_t>(sy) * static_cast<size_t>(w) + static_cast<size_t>(sx)];
      }
    }
    if (!write_keyframe(o, out.keyframe_dir(), index[k], full.data(), images[k].data(), poses[k],
                        mopt.intrinsics, W, H, &error)) {
      return end.error("output", error);
    }
    kjs += std::string(keyframes ? ",\n" : "\n") + "    {\"frame_index\": " +
           std::to_string(index[k]) + ", \"timestamp\": " + num(stamp[k]) +
           ", \"mapper_frames\": " + std::to_string(used) + ", \"frame_indices\": [" +
           std::to_string(index[k + step]) + ", " +
           std::to_string(index[std::min(n - 1, k + used * step)]) +
           "], \"valid_pixels\": " + std::to_string(mapper->stats().valid_pixels) +
           ", \"ms\": " + num(ms) + "}";
    ++keyframes;
    if (!o.quiet) {
      std::fprintf(stderr, "\rkeyframe %d (frame %lld, %d frames)  %.0f ms   ", keyframes,
                   static_cast<long long>(index[k]), static_cast<int>(used), ms);
    }
  }
  if (!o.quiet) std::fprintf(stderr, "\n");
  const int rc = end.finish();
  if (rc != 0) return rc;
  std::printf("%lld frames, %d keyframes mapped at ground-truth poses (%s, %d labels, %s "
              "resolution, %d NB iterations), %.0f ms per keyframe; wrote %s/keyframes/, "
              "summary.json\n",
              static_cast<long long>(n), keyframes, model_desc.c_str(), cv.labels,
              cv.resolution == mapping::CostVolumeResolution::kHalf ? "half" : "full",
              o.nb_iterations, keyframes > 0 ? ms_total / keyframes : 0.0, o.out.c_str());
  return 0;
}

}  // namespace

void add_run_command(CLI::App& app) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* cmd = app.add_subcommand("run", "Track and map a recorded sequence (TUM RGB-D or 7-Scenes)");
  auto* seq_opt = cmd->add_option("--sequence", o->sequence, "Sequence folder");
  cmd->add_option("--camera", o->camera, "Live camera instead of --sequence: v4l2:/dev/videoN or "
                                         "libcamera[:ID] (needs --intrinsics)")
      ->excludes(seq_opt);
  cmd->add_option("--frames", o->frames, "Inclusive 0-based range A:B in rgb.txt order (A: = to "
                                         "the end)");
  cmd->add_option("--model", o->model, "Shipped model NAME (models/NAME/PRECISION/; default "
                                       "deeptam-edge) or a folder with tracking1.dtq [tracking2.dtq "
                                       "tracking3.dtq] (+ mapping_fb.dtq, mapping_nb.dtq, "
                                       "mapping_refine.dtq without --tracking-only)");
  cmd->add_option("--precision", o->precision, "int8 | float: which files of a shipped model")
      ->capture_default_str();
  cmd->add_option("--frame-log", o->frame_log, "--tracking-only: write per-frame quality signals "
                                               "(quality, spreads, failure bits) as CSV");
  cmd->add_option("--random-width", o->random_width,
                  "Without --model: float graphs with random weights at this width (plumbing)");
  cmd->add_flag("--tracking-only", o->tracking_only,
                "Keyframe depth from the sequence (isolated tracking evaluation)");
  cmd->add_option("--isa", o->isa, "Force a kernel path (reference, sse41, avx2, avx512vnni, "
                                   "neon, neon_dot)");
  cmd->add_option("--layout", o->layout, "auto | tum | 7scenes")->capture_default_str();
  cmd->add_option("--intrinsics", o->intrinsics,
                  "Calibration file: fx fy cx cy width height [k1 k2 p1 p2 k3]");
  cmd->add_option("--depth-factor", o->depth_factor,
                  "u16 depth / factor = metres, with --intrinsics (default: the layout's)");
  cmd->add_option("--iterations", o->iterations, "Passes of the tracking levels per frame")
      ->capture_default_str()
      ->check(CLI::Range(1, 16));
  cmd->add_option("--keyframe-distance", o->policy.distance_threshold_m,
                  "New keyframe when the camera moved more than this from it (m)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--keyframe-angle", o->policy.angle_threshold_deg,
                  "New keyframe when the optical axis turned more than this (degrees)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--threads", o->threads, kThreadsHelp)->capture_default_str();
  cmd->add_flag("--quiet", o->quiet, "No progress line");
  cmd->add_option("--on-bad-frame", o->on_bad_frame,
                  "A recorded frame that cannot be read or does not fit: skip (warn, count it in "
                  "summary.json) or stop (the run's error)")
      ->capture_default_str();
  cmd->add_option("--max-bad-frames", o->max_bad_share,
                  "With --on-bad-frame skip: stop as an error when more than this share of the "
                  "frames is bad")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--nb-iterations", o->nb_iterations,
                  "Full loop: narrow-band iterations per mapping")
      ->capture_default_str()
      ->check(CLI::Range(0, mapping::kMaxNarrowBandIterations));
  cmd->add_option("--refine-every", o->refine_every,
                  "Full loop: re-map the active keyframe every N buffered frames (0 = once)")
      ->capture_default_str();
  cmd->add_option("--random-labels", o->random_labels,
                  "With --random-width: depth labels of the random mapping graphs")
      ->capture_default_str();
  cmd->add_flag("--sensor-depth-keyframes", o->sensor_depth_all,
                "Full loop: every keyframe with sensor depth takes it (default: only the first)");
  cmd->add_flag("--no-sensor-depth", o->no_sensor_depth,
                "Full loop: ignore the sequence's depth (small-motion bootstrap)");
  cmd->add_option("--random-resolution", o->random_resolution,
                  "With --random-width / --argmin-oracle: cost volume full | half (the networks "
                  "at 320x240 or 160x128)")
      ->capture_default_str();
  cmd->add_option("--export-ply", o->export_ply,
                  "Mapping modes: write each keyframe as DIR/NNNNNN.ply (binary coloured point "
                  "cloud, world frame)");
  cmd->add_flag("--mapping-only", o->mapping_only,
                "No tracking: map keyframes at given poses (isolated mapping evaluation)");
  cmd->add_option("--poses", o->poses, "With --mapping-only: gt (the sequence's ground truth)");
  cmd->add_option("--keyframe-every", o->keyframe_every,
                  "Mapping only: a keyframe every K frames")
      ->capture_default_str();
  cmd->add_option("--mapping-frames", o->mapping_frames,
                  "Mapping only: frames after the keyframe in its cost volume (1..10)")
      ->capture_default_str();
  cmd->add_option("--frame-step", o->frame_step,
                  "Mapping only: take every S-th frame after the keyframe")
      ->capture_default_str();
  cmd->add_flag("--argmin-oracle", o->argmin_oracle,
                "Mapping only: cost-volume argmin instead of networks (labels from "
                "--random-labels, resolution from --random-resolution)");
  cmd->add_option("--out", o->out, "Output folder (trajectory.txt, summary.json)")->required();
  cmd->callback([o] {
    if (o->sequence.empty() == o->camera.empty()) {
      throw CLI::RequiredError("exactly one of --sequence DIR and --camera SPEC");
    }
    const int rc = run_sequence(*o);  // 0, 1 (error) or 128 + signal
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace cli
}  // namespace deeptam
