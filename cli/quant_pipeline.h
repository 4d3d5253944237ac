// cli/: the dataset side of pipeline calibration and of the end-task report (issue 7), shared
// by `deeptam quantize --model-dir` and tests/quant/quant_accuracy_test.cc:
//   - SEQ_DIR[:A:B] specs, with the 7-Scenes RedKitchen acceptance frames (500-599) refused;
//   - frames read with DatasetSource and resampled to the networks' canonical camera;
//   - a model directory's float32 / int8 networks (1-3 tracking levels, fixed band only or all
//     three mapping networks: the rules of cli/model_dir.h);
//   - end-task figures (RPE with the TUM definitions of trajectory_eval.h, depth L1-rel) and the
//     PNG bar chart (the project's PNG writer).
#ifndef DEEPTAM_CLI_QUANT_PIPELINE_H_
#define DEEPTAM_CLI_QUANT_PIPELINE_H_

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "cli/model_dir.h"
#include "deeptam/geometry/resample.h"
#include "deeptam/mapping/mapper.h"
#include "host/dataset/dataset_source.h"
#include "host/eval/depth_eval.h"
#include "host/eval/trajectory_eval.h"
#include "host/io/image_io.h"
#include "ports/capture/calibration.h"
#include "quant/calibrate.h"
#include "quant/calibrate_pipeline.h"
#include "quant/report.h"

namespace deeptam {
namespace cli {

/// Frames of 7-Scenes RedKitchen that only the acceptance runs may see.
constexpr int64_t kAcceptanceFirst = 500, kAcceptanceLast = 599;

struct SequenceSpec {
  std::string dir;
  dataset::FrameRange range;
  std::string text;  ///< as given
};

/// "DIR" or "DIR:A:B" (inclusive 0-based frame indices). Refuses a range of a RedKitchen folder
/// that reaches the acceptance frames 500-599 (an open range included).
inline bool parse_sequence_spec(const std::string& spec, SequenceSpec* out, std::string* error) {
  out->text = spec;
  out->dir = spec;
  out->range = dataset::FrameRange{};
  const size_t b = spec.rfind(':');
  const size_t a = b == std::string::npos || b == 0 ? std::string::npos : spec.rfind(':', b - 1);
  const auto is_int = [](const std::string& s) {
    return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
      return std::isdigit(static_cast<unsigned char>(c));
    });
  };
  if (a != std::string::npos && is_int(spec.substr(a + 1, b - a - 1)) &&
      is_int(spec.substr(b + 1))) {
    out->dir = spec.substr(0, a);
    if (!dataset::parse_frame_range(spec.substr(a + 1), &out->range, error)) return false;
  }
  std::string lower = out->dir;
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const bool redkitchen = lower.find("redkitchen") != std::string::npos;
  const bool reaches = out->range.last < 0 || out->range.last >= kAcceptanceFirst;
  if (redkitchen && reaches && out->range.first <= kAcceptanceLast) {
    *error = spec +
             ": 7-Scenes RedKitchen frames 500-599 are the acceptance frames and are never "
             "used for calibration or model selection; give a range inside 0-499 (the "
             "selection split is 400-499), e.g. " +
             out->dir + ":400:499";
    return false;
  }
  return true;
}

/// Reads the frames of `spec` at the canonical size (RGB, inverse depth when the frame has
/// depth, ground-truth pose when it has one).
inline bool load_pipeline_frames(const SequenceSpec& spec, std::vector<quant::PipelineFrame>* out,
                                 std::string* error) {
  dataset::DatasetOptions dopt;
  dopt.range = spec.range;
  dataset::DatasetSource src;
  if (src.open(spec.dir, dopt) != Status::kOk) {
    *error = spec.text + ": " + src.last_error();
    return false;
  }
  const capture::SourceInfo& info = src.info();
  const int W = geometry::kCanonicalWidth, H = geometry::kCanonicalHeight;
  geometry::ResamplePlan plan;
  if (geometry::plan_canonical_resample(capture::camera_calibration(info.calibration),
                                        geometry::kCanonicalIntrinsics, W, H,
                                        &plan) != Status::kOk) {
    *error = spec.text + ": cannot map the camera to the canonical intrinsics";
    return false;
  }
  struct Free {
    void operator()(void* p) const { std::free(p); }
  };
  std::unique_ptr<uint8_t, Free> rgb(
      static_cast<uint8_t*>(std::aligned_alloc(64, (info.rgb_bytes() + 63) / 64 * 64)));
  std::unique_ptr<float, Free> depth(
      static_cast<float*>(std::aligned_alloc(64, (info.depth_elements() * 4 + 63) / 64 * 64)));
  std::vector<uint64_t> rgb_scratch(geometry::resample_rgb_scratch_bytes(plan) / 8 + 1);
  std::vector<uint64_t> depth_scratch(geometry::resample_depth_scratch_bytes(plan) / 8 + 1);
  const size_t P = static_cast<size_t>(W) * static_cast<size_t>(H);
  std::vector<float> metric(P);
  capture::Frame f;
  f.rgb = rgb.get();
  f.rgb_capacity = info.rgb_bytes();
  f.depth_m = depth.get();
  f.depth_capacity = info.depth_elements();
  for (;;) {
    if (src.next(&f) != Status::kOk) {
      *error = spec.text + ": " + src.last_error();
      return false;
    }
    if (f.end_of_stream) break;
    quant::PipelineFrame pf;
    pf.index = f.index;
    pf.timestamp = f.timestamp;
    pf.rgb.resize(P * 3);
    if (geometry::resample_rgb_u8(plan, f.rgb, static_cast<size_t>(f.width) * 3, pf.rgb.data(),
                                  rgb_scratch.data(), rgb_scratch.size() * 8) != Status::kOk) {
      *error = spec.text + ": rgb resampling failed";
      return false;
    }
    if (f.has_depth) {
      if (geometry::resample_depth(plan, f.depth_m, metric.data(), depth_scratch.data(),
                                   depth_scratch.size() * 8) != Status::kOk) {
        *error = spec.text + ": depth resampling failed";
        return false;
      }
      pf.inverse_depth.resize(P);
      geometry::depth_to_inverse(metric.data(), P, pf.inverse_depth.data());
    }
    pf.has_pose = f.has_pose;
    pf.world_to_camera.R = f.T_w2c.linear();
    pf.world_to_camera.t = f.T_w2c.translation();
    out->push_back(std::move(pf));
  }
  if (out->empty()) {
    *error = spec.text + ": no frames";
    return false;
  }
  return true;
}

/// What a model directory holds, by the rules of cli/model_dir.h (the ones `deeptam run`
/// uses): tracking1..N.dtq for N = tracking_levels_in(dir) levels (0: no tracking), and
/// mapping_fb.dtq with mapping_nb.dtq and mapping_refine.dtq, or without mapping_nb.dtq the
/// fixed band only (fixed_band_only_in(dir)).
struct ModelDirNets {
  int32_t tracking_levels = 0;
  bool mapping = false;
  bool fixed_band_only = false;
  /// The pipeline options for these networks (tracking_levels, fixed_band_only).
  void apply(quant::PipelineOptions* po) const {
    if (tracking_levels > 0) po->tracking_levels = tracking_levels;
    po->fixed_band_only = fixed_band_only;
  }
  /// Networks of the 6-slot order tracking1-3, mapping_fb/nb/refine that are present.
  bool has(int slot) const {
    return slot < 3 ? slot < tracking_levels : mapping && (slot == 3 || !fixed_band_only);
  }
};

/// Loads the networks of a model directory (ModelDirNets says which: tracking[0..levels-1],
/// mapping[0] or mapping[0..2]; the other slots are left empty).
inline bool load_model_dir(const std::string& dir, quant::Graph tracking[3],
                           quant::Graph mapping[3], ModelDirNets* nets, std::string* error) {
  static const char* const kNames[6] = {"tracking1",  "tracking2",  "tracking3",
                                        "mapping_fb", "mapping_nb", "mapping_refine"};
  *nets = ModelDirNets{};
  nets->tracking_levels = tracking_levels_in(dir);
  nets->mapping = is_file(dir + "/mapping_fb.dtq");
  nets->fixed_band_only = fixed_band_only_in(dir);
  if (!nets->mapping &&
      (is_file(dir + "/mapping_nb.dtq") || is_file(dir + "/mapping_refine.dtq"))) {
    *error = dir + ": has mapping_nb/refine.dtq but no mapping_fb.dtq";
    return false;
  }
  if (nets->mapping && !nets->fixed_band_only && !is_file(dir + "/mapping_refine.dtq")) {
    *error = dir +
             ": has mapping_fb.dtq and mapping_nb.dtq but no mapping_refine.dtq (the "
             "narrow band needs all three; without mapping_nb.dtq: fixed band only)";
    return false;
  }
  if (nets->tracking_levels == 0 && !nets->mapping) {
    *error = dir + ": no tracking1.dtq and no mapping_fb.dtq";
    return false;
  }
  for (int i = 0; i < 6; ++i) {
    if (!nets->has(i)) continue;
    quant::Graph* g = i < 3 ? &tracking[i] : &mapping[i - 3];
    const std::string path = dir + "/" + kNames[i] + ".dtq";
    if (quant::graph_from_file(path, g, error) != Status::kOk) return false;
  }
  return true;
}

inline dataset::List<dataset::StampedPose> stamped(const std::vector<quant::PipelineFrame>& frames,
                                                   const std::vector<geometry::Se3>* est) {
  dataset::List<dataset::StampedPose> l;
  for (size_t i = 0; i < frames.size(); ++i) {
    if (est == nullptr && !frames[i].has_pose) continue;
    const geometry::Se3 c2w = (est != nullptr ? (*est)[i] : frames[i].world_to_camera).inverse();
    dataset::StampedPose sp;
    sp.t = frames[i].timestamp;
    sp.p = c2w.t;
    sp.q = Eigen::Quaterniond(c2w.R).normalized();
    l.push_back(sp);
  }
  return l;
}

/// The TUM evaluation (ATE, RPE 1 frame and 1 s, drift in m/s: trajectory_eval.h) of `est`
/// against `ref` (ref == nullptr: the frames' ground truth), as `deeptam eval traj` gives it.
inline bool evaluate_poses(const std::vector<quant::PipelineFrame>& frames,
                           const std::vector<geometry::Se3>& est,
                           const std::vector<geometry::Se3>* ref, eval::EvalResult* r,
                           std::string* error) {
  return eval::evaluate_trajectory(stamped(frames, ref), stamped(frames, &est), {}, r, error) ==
         Status::kOk;
}

/// RPE (1-frame delta) translational RMSE (m) and rotational RMSE (deg) of `est` against `ref`
/// (ref == nullptr: the frames' ground truth).
inline bool rpe_1frame(const std::vector<quant::PipelineFrame>& frames,
                       const std::vector<geometry::Se3>& est, const std::vector<geometry::Se3>* ref,
                       double* trans_m, double* rot_deg, std::string* error) {
  eval::EvalResult r;
  if (!evaluate_poses(frames, est, ref, &r, error)) return false;
  *trans_m = r.rpe_frame.trans.rmse;
  *rot_deg = r.rpe_frame.rot_deg.rmse;
  return true;
}

/// Mean over keyframes of the L1-rel of `est` against `ref` (ref == nullptr: ground truth).
inline double mean_l1_rel(const std::vector<quant::MappedKeyframe>& est,
                          const std::vector<quant::MappedKeyframe>* ref) {
  std::vector<eval::DepthMetrics> maps;
  for (size_t k = 0; k < est.size(); ++k) {
    const std::vector<float>& r =
        ref != nullptr ? (*ref)[k].inverse_depth : est[k].gt_inverse_depth;
    if (r.size() != est[k].inverse_depth.size()) continue;
    maps.push_back(
        eval::compute_inverse_depth_metrics(est[k].inverse_depth.data(), r.data(), r.size()));
  }
  int used = 0;
  return eval::mean_depth_metrics(maps.data(), maps.size(), &used).l1_rel;
}

/// Fills *row from results already computed over `frames` (poses: one per frame, or empty when
/// there is no tracking; depth: the mapped keyframes, or empty when there is no mapping);
/// `float_poses` / `float_depth` (nullptr for the float row itself) are the float32 results.
inline bool end_task_figures(const std::vector<quant::PipelineFrame>& frames,
                             const std::vector<geometry::Se3>& poses,
                             const std::vector<quant::MappedKeyframe>& depth,
                             const std::vector<geometry::Se3>* float_poses,
                             const std::vector<quant::MappedKeyframe>* float_depth,
                             quant::EndTaskFigures* row, std::string* error) {
  row->frames = static_cast<int64_t>(frames.size());
  if (!poses.empty()) {
    row->has_tracking = true;
    if (!rpe_1frame(frames, poses, nullptr, &row->rpe_trans_m, &row->rpe_rot_deg, error))
      return false;
    if (float_poses != nullptr &&
        !rpe_1frame(frames, poses, float_poses, &row->rpe_trans_vs_float_m,
                    &row->rpe_rot_vs_float_deg, error)) {
      return false;
    }
  }
  if (!depth.empty()) {
    row->has_mapping = true;
    row->keyframes = static_cast<int64_t>(depth.size());
    row->depth_l1_rel = mean_l1_rel(depth, nullptr);
    if (float_depth != nullptr) row->depth_l1_rel_vs_float = mean_l1_rel(depth, float_depth);
  }
  return true;
}

/// Runs one model set (float or int8; tracking / mapping nullptr: not run) over `frames` and
/// fills *row (end_task_figures); the results are returned in *poses / *depth.
inline bool end_task_row(const quant::Graph* tracking, const quant::Graph* mapping,
                         const std::vector<quant::PipelineFrame>& frames,
                         const quant::PipelineOptions& po,
                         const std::vector<geometry::Se3>* float_poses,
                         const std::vector<quant::MappedKeyframe>* float_depth,
                         quant::EndTaskFigures* row, std::vector<geometry::Se3>* poses,
                         std::vector<quant::MappedKeyframe>* depth, std::string* error,
                         const quant::ProgressFn& progress = nullptr) {
  poses->clear();
  depth->clear();
  if (tracking != nullptr &&
      quant::track_sequence(tracking, frames, po, poses, error, progress) != Status::kOk) {
    return false;
  }
  if (mapping != nullptr &&
      quant::map_sequence(mapping, frames, po, depth, error, progress) != Status::kOk) {
    return false;
  }
  return end_task_figures(frames, *poses, *depth, float_poses, float_depth, row, error);
}

/// PNG bar chart of the end-task figures: one panel per metric (RPE t vs GT, RPE t vs float,
/// L1-rel vs GT, L1-rel vs float), one bar per row in the row order, each panel scaled to its
/// largest bar; colours float32 black, minmax grey, percentile blue, mse green (the numbers are
/// in end_task.txt / .json; this writer has no font).
inline bool write_end_task_png(const std::string& path,
                               const std::vector<quant::EndTaskFigures>& rows) {
  const int panels = 4, bar_w = 24, gap = 8, pad = 30, ph = 200;
  const int pw = static_cast<int>(rows.size()) * (bar_w + gap) + gap;
  const int W = pad + panels * (pw + pad), H = ph + 2 * pad;
  std::vector<uint8_t> px(static_cast<size_t>(W) * static_cast<size_t>(H) * 3, 255);
  const auto fill = [&](int x0, int y0, int x1, int y1, uint8_t r, uint8_t g, uint8_t b) {
    for (int y = std::max(0, y0); y < std::min(H, y1); ++y) {
      for (int x = std::max(0, x0); x < std::min(W, x1); ++x) {
        uint8_t* p =
            &px[(static_cast<size_t>(y) * static_cast<size_t>(W) + static_cast<size_t>(x)) * 3];
        p[0] = r, p[1] = g, p[2] = b;
      }
    }
  };
  for (int k = 0; k < panels; ++k) {
    const int x0 = pad + k * (pw + pad);
    fill(x0 - 1, pad - 1, x0 + pw + 1, pad + ph + 1, 200, 200, 200);
    fill(x0, pad, x0 + pw, pad + ph, 255, 255, 255);
    double vmax = 0;
    const auto value = [&](const quant::EndTaskFigures& r) {
      return k == 0   ? r.rpe_trans_m
             : k == 1 ? r.rpe_trans_vs_float_m
             : k == 2 ? r.depth_l1_rel
                      : r.depth_l1_rel_vs_float;
    };
    for (const auto& r : rows) vmax = std::max(vmax, value(r));
    for (size_t i = 0; i < rows.size(); ++i) {
      const double v = vmax > 0 ? value(rows[i]) / vmax : 0.0;
      const int h = static_cast<int>(std::lround(v * (ph - 4)));
      const std::string& m = rows[i].model;
      uint8_t c[3] = {30, 30, 30};
      if (m == "minmax") c[0] = c[1] = c[2] = 150;
      if (m == "percentile") c[0] = 30, c[1] = 80, c[2] = 220;
      if (m == "mse") c[0] = 20, c[1] = 150, c[2] = 40;
      const int bx = x0 + gap + static_cast<int>(i) * (bar_w + gap);
      fill(bx, pad + ph - h, bx + bar_w, pad + ph, c[0], c[1], c[2]);
    }
  }
  return synthetic::write_png_rgb8(path.c_str(), px.data(), W, H, 6) == Status::kOk;
}

}  // namespace cli
}  // namespace deeptam

#endif  // DEEPTAM_CLI_QUANT_PIPELINE_H_
