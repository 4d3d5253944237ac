// deeptam eval traj: trajectory accuracy with the TUM RGB-D benchmark definitions.
// deeptam eval depth: keyframe depth metrics (below, run_eval_depth).
//
//   deeptam eval traj --gt FILE --est FILE [--json] [--plot out.png]
//
// ATE RMSE after rigid (Horn, no scale) alignment of timestamp-associated positions, RPE
// translational and rotational errors for a 1-frame delta and a 1-second delta, and DeepTAM's
// drift per second (m/s). Definitions: docs/datasets.md, docs/design.md 10.1. The maths lives
// in host/eval/trajectory_eval.h (tested there); this file is the CLI and the plot.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <dirent.h>

#include "cli/commands.h"
#include "deeptam/geometry/camera.h"
#include "deeptam/geometry/resample.h"
#include "host/dataset/dataset_source.h"
#include "host/dataset/trajectory.h"
#include "host/eval/depth_eval.h"
#include "host/eval/eval_json.h"
#include "host/eval/trajectory_eval.h"
#include "host/io/image_io.h"
#include "host/io/json_out.h"
#include "ports/capture/calibration.h"

namespace deeptam {
namespace cli {
namespace {

using dataset::List;
using dataset::StampedPose;
using eval::ErrorStats;
using eval::EvalOptions;
using eval::EvalResult;
using eval::RpeResult;

struct EvalTrajOptions {
  std::string gt, est, plot;
  bool json = false;
  double max_difference = dataset::kTumMaxDifference;
  double delta = 1.0;
};

// ---- output ---------------------------------------------------------------------------------

void print_text(const EvalTrajOptions& o, const EvalResult& r) {
  std::printf("poses: gt %zu, est %zu; ATE pairs %zu (|dt| < %g s)\n", r.gt_poses, r.est_poses,
              r.ate.error.count, o.max_difference);
  const ErrorStats& a = r.ate.error;
  std::printf("ATE            rmse %.6f m  mean %.6f  median %.6f  std %.6f  min %.6f  max %.6f\n",
              a.rmse, a.mean, a.median, a.std, a.min, a.max);
  auto line = [](const char* name, const RpeResult& p) {
    if (p.trans.count == 0) {
      std::printf("%-14s no pairs\n", name);
      return;
    }
    std::printf(
        "%-14s trans rmse %.6f m  mean %.6f  median %.6f  max %.6f | rot rmse %.4f deg  "
        "mean %.4f  max %.4f  (%zu pairs)\n",
        name, p.trans.rmse, p.trans.mean, p.trans.median, p.trans.max, p.rot_deg.rmse,
        p.rot_deg.mean, p.rot_deg.max, p.trans.count);
  };
  line("RPE 1 frame", r.rpe_frame);
  char name[32];
  std::snprintf(name, sizeof name, "RPE %g s", o.delta);
  line(name, r.rpe_second);
  if (r.rpe_second.trans.count) std::printf("drift          %.6f m/s\n", r.drift_m_per_s);
}

// ---- plot -----------------------------------------------------------------------------------

// 5x7 glyphs, one byte per row, bit 4 = leftmost column.
struct Glyph {
  char c;
  uint8_t rows[7];
};
constexpr Glyph kFont[] = {
    {'0', {14, 17, 19, 21, 25, 17, 14}}, {'1', {4, 12, 4, 4, 4, 4, 14}},
    {'2', {14, 17, 1, 2, 4, 8, 31}},     {'3', {31, 2, 4, 2, 1, 17, 14}},
    {'4', {2, 6, 10, 18, 31, 2, 2}},     {'5', {31, 16, 30, 1, 1, 17, 14}},
    {'6', {6, 8, 16, 30, 17, 17, 14}},   {'7', {31, 1, 2, 4, 8, 8, 8}},
    {'8', {14, 17, 17, 14, 17, 17, 14}}, {'9', {14, 17, 17, 15, 1, 2, 12}},
    {'.', {0, 0, 0, 0, 0, 12, 12}},      {'-', {0, 0, 0, 31, 0, 0, 0}},
    {':', {0, 12, 12, 0, 12, 12, 0}},    {'(', {2, 4, 8, 8, 8, 4, 2}},
    {')', {8, 4, 2, 2, 2, 4, 8}},        {'/', {1, 1, 2, 4, 8, 16, 16}},
    {'A', {14, 17, 17, 31, 17, 17, 17}}, {'C', {14, 17, 16, 16, 16, 17, 14}},
    {'D', {28, 18, 17, 17, 17, 18, 28}}, {'E', {31, 16, 16, 30, 16, 16, 31}},
    {'F', {31, 16, 16, 30, 16, 16, 16}}, {'G', {14, 17, 16, 23, 17, 17, 15}},
    {'I', {14, 4, 4, 4, 4, 4, 14}},      {'L', {16, 16, 16, 16, 16, 16, 31}},
    {'M', {17, 27, 21, 21, 17, 17, 17}}, {'N', {17, 17, 25, 21, 19, 17, 17}},
    {'O', {14, 17, 17, 17, 17, 17, 14}}, {'P', {30, 17, 17, 30, 16, 16, 16}},
    {'R', {30, 17, 17, 30, 20, 18, 17}}, {'S', {15, 16, 16, 14, 1, 1, 30}},
    {'T', {31, 4, 4, 4, 4, 4, 4}},       {'V', {17, 17, 17, 17, 17, 10, 4}},
    {'W', {17, 17, 17, 21, 21, 21, 10}}, {'X', {17, 17, 10, 4, 10, 17, 17}},
    {'Y', {17, 17, 10, 4, 4, 4, 4}},     {'Z', {31, 1, 2, 4, 8, 16, 31}},
};

struct Rgb {
  uint8_t r, g, b;
};
constexpr Rgb kBlack{0, 0, 0}, kGrey{170, 170, 170}, kRed{220, 30, 30}, kBlue{30, 80, 220},
    kGreen{20, 150, 40};

class Canvas {
 public:
  Canvas(int w, int h)
      : w_(w), h_(h), px_(static_cast<size_t>(w) * static_cast<size_t>(h) * 3, 255) {}
  void set(int x, int y, Rgb c) {
    if (x < 0 || y < 0 || x >= w_ || y >= h_) return;
    uint8_t* p =
        &px_[(static_cast<size_t>(y) * static_cast<size_t>(w_) + static_cast<size_t>(x)) * 3];
    p[0] = c.r;
    p[1] = c.g;
    p[2] = c.b;
  }
  // Bresenham, 2 px wide.
  void line(double x0d, double y0d, double x1d, double y1d, Rgb c) {
    if (!std::isfinite(x0d) || !std::isfinite(y0d) || !std::isfinite(x1d) || !std::isfinite(y1d))
      return;
    int x0 = static_cast<int>(std::lround(x0d)), y0 = static_cast<int>(std::lround(y0d));
    const int x1 = static_cast<int>(std::lround(x1d)), y1 = static_cast<int>(std::lround(y1d));
    const int dx = std::abs(x1 - x0), sx = x0 < x1 ? 1 : -1;
    const int dy = -std::abs(y1 - y0), sy = y0 < y1 ? 1 : -1;
    int err = dx + dy;
    for (int guard = 0; guard < 100000; ++guard) {
      set(x0, y0, c);
      set(x0 + 1, y0, c);
      set(x0, y0 + 1, c);
      if (x0 == x1 && y0 == y1) break;
      const int e2 = 2 * err;
      if (e2 >= dy) {
        err += dy;
        x0 += sx;
      }
      if (e2 <= dx) {
        err += dx;
        y0 += sy;
      }
    }
  }
  void rect(int x0, int y0, int x1, int y1, Rgb c) {
    line(x0, y0, x1, y0, c);
    line(x1, y0, x1, y1, c);
    line(x1, y1, x0, y1, c);
    line(x0, y1, x0, y0, c);
  }
  // Text at 2x scale; lower-case is drawn as upper-case; unknown characters as blanks.
  void text(int x, int y, const std::string& s, Rgb c) {
    for (char ch : s) {
      if (ch >= 'a' && ch <= 'z') ch = static_cast<char>(ch - 'a' + 'A');
      for (const Glyph& g : kFont) {
        if (g.c != ch) continue;
        for (int r = 0; r < 7; ++r) {
          for (int k = 0; k < 5; ++k) {
            if ((g.rows[r] >> (4 - k)) & 1) {
              for (int q = 0; q < 4; ++q) set(x + 2 * k + (q & 1), y + 2 * r + (q >> 1), c);
            }
          }
        }
      }
      x += 12;
    }
  }
  const uint8_t* data() const { return px_.data(); }
  int width() const { return w_; }
  int height() const { return h_; }

 private:
  int w_, h_;
  std::vector<uint8_t> px_;
};

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

// A panel maps data coordinates into the pixel box [x0, x1] x [y0, y1] (y up).
struct Panel {
  int x0, y0, x1, y1;
  double lo_x, hi_x, lo_y, hi_y;
  double px(double x) const { return x0 + (x - lo_x) / (hi_x - lo_x) * (x1 - x0); }
  double py(double y) const { return y1 - (y - lo_y) / (hi_y - lo_y) * (y1 - y0); }
  void frame(Canvas* c, const std::string& title, const std::string& xl,
             const std::string& yl) const {
    c->rect(x0, y0, x1, y1, kGrey);
    c->text(x0, y0 - 22, title, kBlack);
    c->text(x0, y1 + 6, fmt(lo_x), kBlack);
    const std::string hx = fmt(hi_x);
    c->text(x1 - 12 * static_cast<int>(hx.size()), y1 + 6, hx, kBlack);
    c->text((x0 + x1) / 2 - 6 * static_cast<int>(xl.size()), y1 + 6, xl, kBlack);
    const std::string ly = fmt(lo_y), hy = fmt(hi_y);
    c->text(x0 - 12 * static_cast<int>(ly.size()) - 4, y1 - 14, ly, kBlack);
    c->text(x0 - 12 * static_cast<int>(hy.size()) - 4, y0, hy, kBlack);
    c->text(x0 - 12 * static_cast<int>(yl.size()) - 4, (y0 + y1) / 2, yl, kBlack);
  }
};

void range_of(const double* v, size_t n, double* lo, double* hi) {
  *lo = 1e300;
  *hi = -1e300;
  for (size_t i = 0; i < n; ++i) {
    *lo = std::min(*lo, v[i]);
    *hi = std::max(*hi, v[i]);
  }
  if (!(*hi > *lo)) {
    *lo -= 0.5;
    *hi += 0.5;
  }
}

void plot_series(Canvas* c, const Panel& p, const List<double>& t, const List<double>& v, Rgb col) {
  for (size_t i = 1; i < t.size(); ++i)
    c->line(p.px(t[i - 1]), p.py(v[i - 1]), p.px(t[i]), p.py(v[i]), col);
  if (t.size() == 1) c->line(p.px(t[0]) - 2, p.py(v[0]), p.px(t[0]) + 2, p.py(v[0]), col);
}

bool write_plot(const std::string& path, const EvalResult& r, double delta) {
  Canvas cv(1400, 700);
  const eval::AteResult& a = r.ate;
  const size_t n = a.gt.size();
  // Top view: drop the world axis along which the ground truth moves least.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  for (size_t i = 0; i < n; ++i) {
    lo = lo.cwiseMin(a.gt[i]);
    hi = hi.cwiseMax(a.gt[i]);
  }
  int drop = 0;
  (hi - lo).minCoeff(&drop);
  const int ax = drop == 0 ? 1 : 0, ay = drop == 2 ? 1 : 2;
  double bx0 = 1e300, bx1 = -1e300, by0 = 1e300, by1 = -1e300;
  for (size_t i = 0; i < n; ++i) {
    for (const Eigen::Vector3d* p : {&a.gt[i], &a.est_aligned[i]}) {
      bx0 = std::min(bx0, (*p)[ax]);
      bx1 = std::max(bx1, (*p)[ax]);
      by0 = std::min(by0, (*p)[ay]);
      by1 = std::max(by1, (*p)[ay]);
    }
  }
  // Equal aspect: grow the smaller extent.
  const double span = std::max({bx1 - bx0, by1 - by0, 1e-3}) * 1.08;
  const double cx = 0.5 * (bx0 + bx1), cy = 0.5 * (by0 + by1);
  Panel top{110, 60, 690, 640, cx - span / 2, cx + span / 2, cy - span / 2, cy + span / 2};
  static const char* kAxis[3] = {"X", "Y", "Z"};
  top.frame(&cv, std::string("TOP VIEW ") + kAxis[ax] + "-" + kAxis[ay] + " (M)", kAxis[ax],
            kAxis[ay]);
  for (size_t i = 1; i < n; ++i) {
    cv.line(top.px(a.gt[i - 1][ax]), top.py(a.gt[i - 1][ay]), top.px(a.gt[i][ax]),
            top.py(a.gt[i][ay]), kBlack);
    cv.line(top.px(a.est_aligned[i - 1][ax]), top.py(a.est_aligned[i - 1][ay]),
            top.px(a.est_aligned[i][ax]), top.py(a.est_aligned[i][ay]), kRed);
  }
  cv.text(130, 70, "GT", kBlack);
  cv.text(130, 90, "EST (ALIGNED)", kRed);

  // Errors over time (seconds from the first gt pair).
  double t0 = n ? a.stamp[0] : 0;
  List<double> ta, tr;
  for (size_t i = 0; i < n; ++i) ta.push_back(a.stamp[i] - t0);
  for (size_t i = 0; i < r.rpe_second.stamp.size(); ++i) tr.push_back(r.rpe_second.stamp[i] - t0);
  double tlo, thi, elo, ehi;
  range_of(ta.data(), ta.size(), &tlo, &thi);
  range_of(a.per_pair.data(), a.per_pair.size(), &elo, &ehi);
  Panel ate{840, 60, 1370, 300, tlo, thi, 0, std::max(ehi, 1e-9) * 1.05};
  ate.frame(&cv, "ATE (M) OVER TIME", "S", "M");
  plot_series(&cv, ate, ta, a.per_pair, kBlue);
  if (tr.size()) {
    double rlo, rhi;
    range_of(r.rpe_second.trans_err.data(), r.rpe_second.trans_err.size(), &rlo, &rhi);
    Panel rp{840, 400, 1370, 640, tlo, thi, 0, std::max(rhi, 1e-9) * 1.05};
    rp.frame(&cv, "RPE " + fmt(delta) + " S TRANS (M) OVER TIME", "S", "M");
    plot_series(&cv, rp, tr, r.rpe_second.trans_err, kGreen);
  } else {
    cv.text(840, 500, "RPE: NO PAIRS", kBlack);
  }
  return synthetic::write_png_rgb8(path.c_str(), cv.data(), cv.width(), cv.height(), 6) ==
         Status::kOk;
}

// Bad input (a trajectory that cannot be read or evaluated) is kInvalidArgument, exit 2; a plot
// that cannot be written is kDeviceError, exit 1.
Status run_eval_traj(const EvalTrajOptions& o) {
  std::string error;
  List<StampedPose> gt, est;
  if (dataset::read_tum_trajectory(o.gt, &gt, &error) != Status::kOk ||
      dataset::read_tum_trajectory(o.est, &est, &error) != Status::kOk) {
    std::fprintf(stderr, "deeptam eval traj: %s\n", error.c_str());
    return Status::kInvalidArgument;
  }
  EvalOptions eo;
  eo.max_difference = o.max_difference;
  eo.rpe_delta_s = o.delta;
  EvalResult r;
  if (eval::evaluate_trajectory(gt, est, eo, &r, &error) != Status::kOk) {
    std::fprintf(stderr, "deeptam eval traj: %s\n", error.c_str());
    return Status::kInvalidArgument;
  }
  if (o.json) {
    std::fputs(io::json_document(eval::trajectory_json(r, eo)).c_str(), stdout);
  } else {
    print_text(o, r);
  }
  if (!o.plot.empty() && !write_plot(o.plot, r, o.delta)) {
    std::fprintf(stderr, "deeptam eval traj: cannot write %s\n", o.plot.c_str());
    return Status::kDeviceError;
  }
  return Status::kOk;
}

// ---- eval depth ------------------------------------------------------------------------------
//
//   deeptam eval depth --gt SEQUENCE_DIR --est KEYFRAME_DIR [--json] [--layout L]
//
// For every KEYFRAME_DIR/NNNNNN.depth.png (16-bit mm, 0 = invalid; NNNNNN = the frame's 0-based
// index in rgb.txt order) the sequence's depth of frame NNNNNN is brought to the estimate's grid
// by the canonical resampler (nearest for depth, the one `deeptam run` uses), and the §10.2
// metrics are computed over pixels valid in both (eval::compute_depth_metrics). Per keyframe
// and the mean over keyframes. GT depth is used as the dataset delivers it: 7-Scenes depth is not
// registered to colour (shared/data/README.md) and is NOT re-projected here (stated in the output).

struct EvalDepthOptions {
  std::string gt, est, layout = "auto", intrinsics;
  bool json = false;
};

// Every failure exits 1.
Status run_eval_depth(const EvalDepthOptions& o) {
  const auto fail = [](const std::string& m) {
    std::fprintf(stderr, "deeptam eval depth: %s\n", m.c_str());
    return Status::kInvalidArgument;
  };
  DIR* dir = ::opendir(o.est.c_str());
  if (dir == nullptr) return fail("cannot open " + o.est);
  std::vector<int64_t> indices;
  while (dirent* e = ::readdir(dir)) {
    const std::string n = e->d_name;
    const std::string suffix = ".depth.png";
    if (n.size() > suffix.size() &&
        n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0) {
      indices.push_back(std::atoll(n.substr(0, n.size() - suffix.size()).c_str()));
    }
  }
  ::closedir(dir);
  std::sort(indices.begin(), indices.end());
  if (indices.empty()) return fail("no NNNNNN.depth.png in " + o.est);
  std::vector<std::pair<int64_t, eval::DepthMetrics>> rows;
  std::string layout_name;
  for (int64_t idx : indices) {
    char name[64];
    std::snprintf(name, sizeof name, "/%06lld.depth.png", static_cast<long long>(idx));
    synthetic::HeapArray<uint16_t> est;
    int w = 0, h = 0;
    if (synthetic::read_png_gray16((o.est + name).c_str(), &est, &w, &h) != Status::kOk) {
      return fail(std::string("cannot read ") + o.est + name);
    }
    dataset::DatasetOptions dopt;
    std::string error;
    const std::string range = std::to_string(idx) + ":" + std::to_string(idx);
    if (!dataset::parse_frame_range(range, &dopt.range, &error)) return fail(error);
    if (!dataset::parse_layout(o.layout, &dopt.layout)) return fail("unknown layout");
    dopt.intrinsics_file = o.intrinsics;
    dataset::DatasetSource src;
    if (src.open(o.gt, dopt) != Status::kOk) return fail(src.last_error());
    layout_name = dopt.layout == dataset::Layout::kSevenScenes ? "7scenes" : o.layout;
    const capture::SourceInfo& info = src.info();
    std::vector<float> raw(info.depth_elements());
    std::vector<uint8_t> rgb(info.rgb_bytes() + 64);
    // 64-byte aligned buffers for the source.
    std::unique_ptr<float, void (*)(void*)> draw(
        static_cast<float*>(std::aligned_alloc(64, (raw.size() * 4 + 63) / 64 * 64)), std::free);
    std::unique_ptr<uint8_t, void (*)(void*)> crgb(
        static_cast<uint8_t*>(std::aligned_alloc(64, (rgb.size() + 63) / 64 * 64)), std::free);
    capture::Frame f;
    f.rgb = crgb.get();
    f.rgb_capacity = info.rgb_bytes();
    f.depth_m = draw.get();
    f.depth_capacity = info.depth_elements();
    if (src.next(&f) != Status::kOk || f.end_of_stream)
      return fail("no frame " + range + " in " + o.gt);
    if (!f.has_depth) return fail("frame " + std::to_string(idx) + " has no depth");
    const geometry::CameraCalibration cam = capture::camera_calibration(info.calibration);
    geometry::ResamplePlan plan;
    if (geometry::plan_canonical_resample(cam, geometry::kCanonicalIntrinsics, w, h, &plan) !=
        Status::kOk) {
      return fail("cannot map the camera to the canonical intrinsics");
    }
    std::vector<float> gt(static_cast<size_t>(w) * static_cast<size_t>(h));
    std::vector<uint64_t> scratch(geometry::resample_depth_scratch_bytes(plan) / 8 + 1);
    if (geometry::resample_depth(plan, f.depth_m, gt.data(), scratch.data(), scratch.size() * 8) !=
        Status::kOk) {
      return fail("depth resampling failed");
    }
    std::vector<float> d(gt.size());
    for (size_t i = 0; i < d.size(); ++i)
      d[i] = est[i] > 0 ? static_cast<float>(est[i]) / 1000.0f : 0.0f;
    rows.emplace_back(idx, eval::compute_depth_metrics(d.data(), gt.data(), d.size()));
  }
  std::vector<eval::DepthMetrics> maps;
  for (const auto& r : rows) maps.push_back(r.second);
  int used = 0;
  const eval::DepthMetrics mean = eval::mean_depth_metrics(maps.data(), maps.size(), &used);
  const char* note =
      "GT depth as the dataset delivers it, resampled to the estimate's canonical "
      "grid (nearest); 7-Scenes depth is not registered to colour and is not "
      "re-projected";
  if (o.json) {
    io::Json keyframes = io::Json::array();
    for (const auto& r : rows) {
      keyframes.push_back(
          {{"frame_index", r.first}, {"metrics", eval::depth_metrics_json(r.second)}});
    }
    std::fputs(io::json_document({{"keyframes", std::move(keyframes)},
                                  {"mean_over_keyframes", eval::depth_metrics_json(mean)},
                                  {"keyframes_evaluated", used},
                                  {"note", note}})
                   .c_str(),
               stdout);
  } else {
    std::printf("%-8s %9s %8s %8s %8s %8s %8s\n", "frame", "pixels", "sc-inv", "L1-rel", "L1-inv",
                "rmse", "d<1.25");
    for (const auto& r : rows) {
      const eval::DepthMetrics& m = r.second;
      std::printf("%-8lld %9lld %8.4f %8.4f %8.4f %8.4f %8.4f\n", static_cast<long long>(r.first),
                  static_cast<long long>(m.count), m.sc_inv, m.l1_rel, m.l1_inv, m.rmse, m.delta1);
    }
    std::printf("mean     %9lld %8.4f %8.4f %8.4f %8.4f %8.4f  (%d keyframes)\n%s\n",
                static_cast<long long>(mean.count), mean.sc_inv, mean.l1_rel, mean.l1_inv,
                mean.rmse, mean.delta1, used, note);
  }
  return Status::kOk;
}

}  // namespace

void add_eval_command(CLI::App& app) {
  CLI::App* eval = app.add_subcommand("eval", "Evaluate results against ground truth");
  eval->require_subcommand(1);
  auto o = std::make_shared<EvalTrajOptions>();
  CLI::App* traj = eval->add_subcommand(
      "traj", "ATE and RPE of a TUM trajectory (TUM RGB-D benchmark definitions)");
  traj->add_option("--gt", o->gt,
                   "Ground truth, TUM format (timestamp tx ty tz qx qy qz qw, camera-to-world)")
      ->required();
  traj->add_option("--est", o->est, "Estimate, TUM format")->required();
  traj->add_flag("--json", o->json, "Print JSON");
  traj->add_option("--plot", o->plot,
                   "Write a PNG: top view of both trajectories, errors over time");
  traj->add_option("--max-difference", o->max_difference, "ATE timestamp association limit, s")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  traj->add_option("--delta", o->delta, "Time delta of the per-second RPE, s")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  traj->callback([o] {
    const Status s = run_eval_traj(*o);
    if (s != Status::kOk) throw CLI::RuntimeError(s == Status::kInvalidArgument ? 2 : 1);
  });
  auto d = std::make_shared<EvalDepthOptions>();
  CLI::App* depth = eval->add_subcommand(
      "depth",
      "Keyframe depth errors (sc-inv, L1-rel, L1-inv and the other ARCHITECTURE.md 10.2 metrics)");
  depth->add_option("--gt", d->gt, "Sequence folder (TUM RGB-D or 7-Scenes layout) with depth")
      ->required();
  depth->add_option("--est", d->est, "Folder of NNNNNN.depth.png (16-bit mm), e.g. OUT/keyframes")
      ->required();
  depth->add_option("--layout", d->layout, "auto | tum | 7scenes")->capture_default_str();
  depth->add_option("--intrinsics", d->intrinsics, "Calibration file of the sequence");
  depth->add_flag("--json", d->json, "Print JSON");
  depth->callback([d] {
    if (run_eval_depth(*d) != Status::kOk) throw CLI::RuntimeError(1);
  });
}

}  // namespace cli
}  // namespace deeptam
