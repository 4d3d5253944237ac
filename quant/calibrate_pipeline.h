// Calibration through the float pipeline (issue 7): the tracker and the mapper run over a
// sequence with float32 networks, and the inputs each network receives there (rendered
// keyframes and flow inputs at every tracking level, fixed- and narrow-band cost volumes,
// D_nb1 for refine) are recorded as CalibSamples, so every input has its true distribution.
// The same drivers run any model set (float or int8) for the end-task figures: tracking-only
// poses (keyframes take the frames' ground-truth depth) and mapping-only keyframe depth
// (ground-truth poses).
//
// Host side (quant/): allocates freely, never throws. Deterministic for a given model and frame
// list. Frames are already at the networks' canonical size (cli/quant_pipeline.h reads them).
#ifndef DEEPTAM_QUANT_CALIBRATE_PIPELINE_H_
#define DEEPTAM_QUANT_CALIBRATE_PIPELINE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "deeptam/geometry/se3.h"
#include "deeptam/status.h"
#include "quant/calibrate.h"

namespace deeptam {
namespace quant {

/// One frame at the canonical size (geometry::kCanonicalWidth × kCanonicalHeight).
struct PipelineFrame {
  int64_t index = 0;  ///< 0-based index in the sequence
  double timestamp = 0;
  std::vector<uint8_t> rgb;          ///< u8 H×W×3
  std::vector<float> inverse_depth;  ///< H×W (m⁻¹; invalid: non-finite or <= 0); empty: none
  bool has_pose = false;
  geometry::Se3 world_to_camera;  ///< ground truth
};

struct PipelineOptions {
  /// Record the tracking inputs of every k-th tracked frame (bounds the sample memory).
  int32_t tracking_sample_every = 2;
  /// Mapping: a keyframe every k frames, mapped from the frames between it and the next one
  /// (at most the cost volume's frame count), with ground-truth poses.
  int32_t keyframe_every = 8;
  int32_t nb_iterations = 2;
  /// Tracking levels run (1..3, coarse first): levels[0 .. tracking_levels-1] are used, the
  /// others are not read and may be empty (a coarse model: TrackerOptions::levels).
  int32_t tracking_levels = 3;
  /// Mapping with the fixed-band network only (nets[0]); nets[1], nets[2] are not read and may
  /// be empty, and no narrow-band iteration runs (nb_iterations is ignored):
  /// MapperOptions::fixed_band_only.
  bool fixed_band_only = false;
};

/// One mapped keyframe: its frame index and inverse depth at the cost-volume size, with the
/// ground-truth inverse depth brought to that size (nearest: every second pixel at half
/// resolution).
struct MappedKeyframe {
  int64_t frame_index = 0;
  int32_t width = 0, height = 0;
  std::vector<float> inverse_depth, gt_inverse_depth;
};

/// The tracker with float networks `levels[0 .. options.tracking_levels-1]` (tracking1..3) over
/// `frames` (tracking-only:
/// the first frame with depth is the keyframe at its ground-truth pose, the keyframe policy
/// picks later keyframes, which take their frame's depth). The two inputs of each level at every
/// tracking_sample_every-th frame are appended to out[level - 1]. kInvalidArgument (message in
/// *error) for a wrong model or too few frames. `world_to_camera` (may be null) receives the
/// float32 trajectory (what track_sequence gives for these models), so the end task needs no
/// second float run.
Status collect_tracking_samples(const Graph levels[3], const std::vector<PipelineFrame>& frames,
                                const PipelineOptions& options, std::vector<CalibSample> out[3],
                                std::string* error, const ProgressFn& progress = nullptr,
                                std::vector<geometry::Se3>* world_to_camera = nullptr);

/// The mapper with float networks nets[0..2] (mapping_fb, mapping_nb, mapping_refine; only
/// nets[0] with options.fixed_band_only; labels and resolution from the fb model's metadata)
/// over the keyframes of `frames` (ground-truth poses): the fb_input of every fixed band, the
/// nb_input (and d_prev) of every narrow-band iteration and the refine_input of every refinement
/// are appended to out[0..2] (out[1], out[2] stay empty with fixed_band_only). `keyframes`
/// (may be null) receives the float32 keyframe depths (as map_sequence gives them).
Status collect_mapping_samples(const Graph nets[3], const std::vector<PipelineFrame>& frames,
                               const PipelineOptions& options, std::vector<CalibSample> out[3],
                               std::string* error, const ProgressFn& progress = nullptr,
                               std::vector<MappedKeyframe>* keyframes = nullptr);

/// Tracking-only run (as collect_tracking_samples, options.tracking_levels levels) with any
/// precision: the estimated world-to-camera pose of every frame.
Status track_sequence(const Graph levels[3], const std::vector<PipelineFrame>& frames,
                      const PipelineOptions& options, std::vector<geometry::Se3>* world_to_camera,
                      std::string* error, const ProgressFn& progress = nullptr);

/// Mapping-only run with ground-truth poses (as collect_mapping_samples, fixed band only with
/// options.fixed_band_only) with any precision.
Status map_sequence(const Graph nets[3], const std::vector<PipelineFrame>& frames,
                    const PipelineOptions& options, std::vector<MappedKeyframe>* out,
                    std::string* error, const ProgressFn& progress = nullptr);

}  // namespace quant
}  // namespace deeptam

#endif  // DEEPTAM_QUANT_CALIBRATE_PIPELINE_H_
