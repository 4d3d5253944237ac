// What the three modes of `deeptam run` share (cli/cmd_run.cc describes the command; the modes
// are run_tracking.cc, run_mapping.cc and run_full.cc): the options, model loading, the frames'
// source, the one frame loop, the keyframe files and how a run ends.
#ifndef DEEPTAM_CLI_RUN_COMMON_H_
#define DEEPTAM_CLI_RUN_COMMON_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "cli/mapped_file.h"
#include "cli/run_output.h"
#include "cli/status_exit.h"
#include "deeptam/geometry/camera.h"
#include "deeptam/geometry/se3.h"
#include "deeptam/mapping/mapper.h"
#include "deeptam/model.h"
#include "deeptam/system/deeptam_system.h"
#include "deeptam/tracking/tracker.h"
#include "host/dataset/dataset_source.h"
#include "host/io/json_out.h"
#include "ports/capture/frame_source.h"
#include "quant/deeptam_graphs.h"

namespace deeptam {
namespace cli {

constexpr const char* kRunTool = "deeptam run";

struct RunOptions {
  std::string sequence, frames, model, out, isa, intrinsics, layout = "auto";
  std::string precision = "int8";
  int tracking_levels = tracking::kNumLevels;  // from the model folder (tracking_levels_in)
  bool fixed_band_only = false;  // the model folder has mapping_fb.dtq but no mapping_nb.dtq
  std::string frame_log;         // --tracking-only: per-frame quality signals (CSV)
  std::string camera;            // --camera v4l2:/dev/videoN | libcamera[:ID] (cli/camera_source.h)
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
  // --background-mapping: "" = keyframes mapped inside the frame; "ready" or a frame count (the
  // keyframe's activation, SystemOptions::activate_after_frames).
  std::string background_mapping;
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

/// The three modes; `o` has been checked and its model folder resolved (cmd_run.cc).
Status run_tracking_only(const RunOptions& o);
Status run_mapping_only(const RunOptions& o);
Status run_full(const RunOptions& o);

/// "deeptam run: WHAT: MESSAGE" on stderr; returns an error.
inline Status run_fail(const char* what, const std::string& msg) {
  return fail(kRunTool, what, msg);
}

/// The models of a run, by slot (each mode numbers its own).
struct LoadedModels {
  static constexpr int kSlots = 6;
  ModelView views[kSlots];
  MappedFile files[kSlots];
  quant::ModelBlob blobs[kSlots];
  std::string desc;  // the "model" of summary.json
};

/// OUT.model/ARCH.dtq mapped into slot `slot` of *m, or (--random-width) ARCH built with random
/// weights (random_labels: the mapping graphs' labels, nullptr to keep the default), parsed into
/// m->views[slot]. Without either, the error `no_model_msg`. Errors are printed.
Status load_model(const RunOptions& o, const std::string& arch, const int* random_labels,
                  const char* no_model_msg, int slot, LoadedModels* m);

/// The full loop's networks by slot: kFullLoopArch[i] in slot i (a coarse tracking model and
/// a fixed-band-only folder leave their missing slots empty).
constexpr const char* kFullLoopArch[LoadedModels::kSlots] = {
    "tracking1", "tracking2", "tracking3", "mapping_fb", "mapping_nb", "mapping_refine"};
/// The full loop's models of `o` (run_full.cc; `deeptam simulate` loads the same).
Status load_full_loop_models(const RunOptions& o, LoadedModels* m);
/// The full loop's system options for `o` and its models (one definition, so `deeptam
/// simulate` runs exactly the system `deeptam run` does). Errors are printed.
Status full_loop_options(const RunOptions& o, const LoadedModels& models,
                         system::SystemOptions* sopt);

/// DEEPTAM_ISA, then --isa, and --threads into the engine options. Errors are printed.
Status engine_isa_options(const RunOptions& o, EngineOptions* engine);

/// The frames of a run: a live camera (--camera) or a recorded sequence (--sequence).
struct FrameInput {
  dataset::DatasetSource dataset;
  std::unique_ptr<capture::FrameSource> camera;
  capture::FrameSource& source() {
    return camera ? *camera : static_cast<capture::FrameSource&>(dataset);
  }
  bool live() const { return camera != nullptr; }
};

/// Opens o.camera or o.sequence into *in (--frames, --layout, --intrinsics, --depth-factor).
/// Errors are printed.
Status open_frames(const RunOptions& o, FrameInput* in);

BadFramePolicy bad_frame_policy(const RunOptions& o);

/// How a frame loop reports an error WHAT: MESSAGE (printing it); returns that error.
using FrameErrorFn = std::function<Status(const char* what, const std::string& msg)>;
/// One frame of the source; an error ends the loop (reported by the function itself).
using FrameFn = std::function<Status(const capture::Frame& frame)>;

/// The one frame loop of every mode: reads in's frames until the end of the stream or a stop
/// signal (*stopped, may be null) and hands each to on_frame. A frame that cannot be read ends
/// a live camera's run (unplugged, stalled) through `error` ("sequence"); a recorded one is
/// skipped as *bad decides. *read_ms (may be null) adds up the reading time.
Status frame_loop(FrameInput* in, BadFrames* bad, const FrameErrorFn& error,
                  const FrameFn& on_frame, double* read_ms, bool* stopped);

/// summary.json for a run's status ("running", "complete", "interrupted", "error: ...").
using SummaryFn = std::function<io::Json(const std::string& status)>;

/// How a run of any mode ends once its output folder is open: start() writes summary.json
/// "running"; error() closes the progress line and ends the run with that error (printed as
/// one line that also says when summary.json could not be updated: a full disk refuses both);
/// finish() ends it after its loop: complete, or interrupted by a signal (the stop line is
/// printed, exit_code() gives 128 + the signal). Each closes trajectory.txt and writes
/// summary.json with the run's status when it ends the run.
struct RunEnd {
  RunOutput* out;
  const SummaryFn* summary;
  const int64_t* frames;
  bool progress_line;
  Status start() const;
  Status error(const char* what, const std::string& msg) const;
  Status finish() const;
};

/// "half" or "full".
const char* resolution_name(mapping::CostVolumeResolution r);

/// Labels and cost-volume resolution of a W×H input from the fixed-band model's metadata: half
/// when its resolution is the half-resolution cost volume's network size (160x128 at 320x240).
void cost_volume_from_model(const ModelView& fb, int W, int H, mapping::CostVolumeConfig* cv);

/// Writes keyframe `frame_index`'s outputs, each file atomically: KF_DIR/NNNNNN.depth.png (u16
/// mm), NNNNNN.preview.png and, with --export-ply, PLY_DIR/NNNNNN.ply. inv: W×H inverse depth,
/// rgb: W×H×3, its pose. kDeviceError with "PATH: reason" in *error.
Status write_keyframe(const RunOptions& o, const std::string& kf_dir, int64_t frame_index,
                      const float* inv, const uint8_t* rgb, const geometry::Se3& world_to_camera,
                      const geometry::NormalizedIntrinsics& k, int W, int H, std::string* error);

}  // namespace cli
}  // namespace deeptam

#endif  // DEEPTAM_CLI_RUN_COMMON_H_
