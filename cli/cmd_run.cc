// deeptam run: track (and map) a recorded sequence (TUM RGB-D or 7-Scenes layout) or a live
// camera (--camera, cli/camera_source.h; not with --mapping-only).
//
//   deeptam run --sequence DIR [--frames A:B] --model DIR [--tracking-only] [--isa NAME] --out OUT
//
// Every mode writes as it goes (cli/run_output.h, docs/reliability.md "Outputs"): a stop by
// SIGINT/SIGTERM, a full disk or a bad recorded frame keeps what was done. The modes share one
// frame loop (cli/run_common.h); each has its own file: run_full.cc, run_tracking.cc,
// run_mapping.cc.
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

#include <cstdio>
#include <memory>
#include <string>

#include "cli/commands.h"
#include "cli/model_dir.h"
#include "cli/run_common.h"
#include "cli/status_exit.h"
#include "cli/stop_signal.h"
#include "cli/threads_option.h"

namespace deeptam {
namespace cli {
namespace {

// --model NAME|DIR (default: the shipped deeptam-edge) -> a folder of .dtq files, with the
// tracking levels and mapping networks it has.
Status resolve_model(RunOptions* o) {
  std::string dir, error;
  if (!resolve_model_dir(o->model.empty() ? kDefaultModelName : o->model, o->precision, &dir,
                         &error)) {
    return run_fail("model", error);
  }
  o->model = dir;
  o->tracking_levels = tracking_levels_in(dir);
  if (o->tracking_levels == 0 && !o->mapping_only) {
    return run_fail("model", dir + " has no tracking1.dtq");
  }
  if (fixed_band_only_in(dir)) {
    o->fixed_band_only = true;
    if (o->nb_iterations != 0 && !o->quiet) {
      std::fprintf(stderr,
                   "deeptam run: %s has no narrow-band networks: fixed band only "
                   "(--nb-iterations 0)\n",
                   dir.c_str());
    }
    o->nb_iterations = 0;
  }
  return Status::kOk;
}

Status run_sequence(RunOptions o) {
  install_stop_handler();  // SIGINT / SIGTERM: finish the frame, write everything, exit 130 / 143
  if (o.random_width > 0 && !o.model.empty()) return run_fail("--random-width", "excludes --model");
  if (o.random_width <= 0 && !o.argmin_oracle) DEEPTAM_RETURN_IF_ERROR(resolve_model(&o));
  if (o.on_bad_frame != "skip" && o.on_bad_frame != "stop") {
    return run_fail("--on-bad-frame", "'" + o.on_bad_frame + "' is not skip or stop");
  }
  if (o.random_resolution != "full" && o.random_resolution != "half") {
    return run_fail("--random-resolution", "'" + o.random_resolution + "' is not full or half");
  }
  if (!o.background_mapping.empty() && (o.mapping_only || o.tracking_only)) {
    return run_fail("--background-mapping",
                    "is for the full loop (no --tracking-only or "
                    "--mapping-only)");
  }
  if (o.mapping_only) {
    if (o.tracking_only) return run_fail("--mapping-only", "excludes --tracking-only");
    if (!o.camera.empty()) {
      return run_fail("--mapping-only", "needs --sequence (ground-truth poses)");
    }
    return run_mapping_only(o);
  }
  return o.tracking_only ? run_tracking_only(o) : run_full(o);
}

}  // namespace

void add_run_command(CLI::App& app) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* cmd =
      app.add_subcommand("run", "Track and map a recorded sequence (TUM RGB-D or 7-Scenes)");
  auto* seq_opt = cmd->add_option("--sequence", o->sequence, "Sequence folder");
  cmd->add_option("--camera", o->camera,
                  "Live camera instead of --sequence: v4l2:/dev/videoN or "
                  "libcamera[:ID] (needs --intrinsics)")
      ->excludes(seq_opt);
  cmd->add_option("--frames", o->frames,
                  "Inclusive 0-based range A:B in rgb.txt order (A: = to "
                  "the end)");
  cmd->add_option("--model", o->model,
                  "Shipped model NAME (models/NAME/PRECISION/; default deeptam-edge) or a folder "
                  "with tracking1.dtq [tracking2.dtq tracking3.dtq] (+ mapping_fb.dtq, "
                  "mapping_nb.dtq, mapping_refine.dtq without --tracking-only)");
  cmd->add_option("--precision", o->precision, "int8 | float: which files of a shipped model")
      ->capture_default_str();
  cmd->add_option("--frame-log", o->frame_log,
                  "--tracking-only: write per-frame quality signals "
                  "(quality, spreads, failure bits) as CSV");
  cmd->add_option("--random-width", o->random_width,
                  "Without --model: float graphs with random weights at this width (plumbing)");
  cmd->add_flag("--tracking-only", o->tracking_only,
                "Keyframe depth from the sequence (isolated tracking evaluation)");
  cmd->add_option("--isa", o->isa,
                  "Force a kernel path (reference, sse41, avx2, avx512vnni, "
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
  cmd->add_option("--background-mapping", o->background_mapping,
                  "Full loop: map keyframes on their own thread and pool while tracking goes on "
                  "against the previous keyframe. LAG (frames): a mapped keyframe is used from "
                  "the LAG-th frame after the one that made it, waiting for its mapping if need "
                  "be (results independent of timing); ready: from the first frame after its "
                  "mapping finished (live cameras; results depend on timing). Of --threads N, "
                  "N - N/2 track and N/2 (at least 1) map");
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
  cmd->add_option("--keyframe-every", o->keyframe_every, "Mapping only: a keyframe every K frames")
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
    const int rc = exit_code(run_sequence(*o));  // 0, 1 (error) or 128 + signal
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace cli
}  // namespace deeptam
