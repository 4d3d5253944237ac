// deeptam render: synthetic RGB-D sequences in TUM RGB-D layout (host/synthetic).
//
//   deeptam render --scenes N --frames M --size 320x240 --out DIR [--seed S] [--textures DIR]
//                  [--motion-blur F --blur-samples K] [--ao] [--supersample S]
//
// One folder per scene (DIR/scene_0000, ...), each with rgb/*.png, depth/*.png (16-bit,
// depth_factor 5000), rgb.txt, depth.txt, associations.txt, groundtruth.txt (camera-to-world,
// `t tx ty tz qx qy qz qw`) and intrinsics.txt (`fx fy cx cy depth_factor width height`).
// Scenes run in parallel (each frame is rendered with a fixed row split, so the output does not
// depend on --threads). Statistics of the whole set are printed at the end.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "cli/cli_util.h"
#include "cli/commands.h"
#include "cli/stop_signal.h"
#include "host/io/image_io.h"
#include "host/synthetic/settings.h"
#include "host/synthetic/synthetic_source.h"

namespace deeptam {
namespace cli {
namespace {

using synthetic::Frame;
using synthetic::SyntheticConfig;
using synthetic::SyntheticSource;
using synthetic::TextureLibrary;

constexpr double kDepthFactor = synthetic::kTumDepthFactor;  // png value / 5000 = metres

struct RenderCliOptions {
  synthetic::SyntheticSettings set;  // everything that changes the rendered frames
  std::string out;
  int threads = 0;  // 0 = all cores; split between scenes and row bands
  int png_level = 3;
  bool quiet = false;
  std::string contact_sheet;  // write a contact sheet PNG instead of a dataset
  int sheet_columns = 3;
};

// Histograms and motion statistics, merged in scene order.
struct Stats {
  static constexpr int kDepthBins = 12;
  static constexpr double kDepthEdges[kDepthBins] = {0.4, 0.7, 1.0, 1.5, 2.0,  3.0,
                                                     4.0, 5.0, 6.0, 8.0, 10.0, 13.1};
  uint64_t depth_bins[kDepthBins + 2] = {};  // [0] invalid, [1] < 0.4, ..., [last] >= 13.1
  uint64_t pixels = 0;
  double depth_sum = 0;
  std::vector<double> trans;  // metres between consecutive frames
  std::vector<double> rot;    // degrees between consecutive frames
  int kinds[6] = {};

  void add_depth(const float* d, size_t n) {
    for (size_t i = 0; i < n; ++i) {
      const double z = d[i];
      ++pixels;
      if (!(z > 0)) {
        ++depth_bins[0];
        continue;
      }
      depth_sum += z;
      int b = 1;
      while (b <= kDepthBins && z >= kDepthEdges[b - 1]) ++b;
      ++depth_bins[b];
    }
  }
  void merge(const Stats& o) {
    for (int i = 0; i < kDepthBins + 2; ++i) depth_bins[i] += o.depth_bins[i];
    pixels += o.pixels;
    depth_sum += o.depth_sum;
    trans.insert(trans.end(), o.trans.begin(), o.trans.end());
    rot.insert(rot.end(), o.rot.begin(), o.rot.end());
    for (int i = 0; i < 6; ++i) kinds[i] += o.kinds[i];
  }
};
constexpr double Stats::kDepthEdges[Stats::kDepthBins];

std::string scene_dir(const std::string& out, int scene) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "/scene_%04d", scene);
  return out + buf;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i =
      std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}

// Renders and writes one scene. Returns an empty string or an error message.
std::string render_scene(SyntheticSource* src, int scene, const RenderCliOptions& o,
                         std::atomic<int>* done, Stats* stats) {
  const SyntheticConfig& cfg = src->config();
  const std::string dir = scene_dir(o.out, scene);
  if (!make_dirs(dir + "/rgb") || !make_dirs(dir + "/depth")) return "cannot create " + dir;
  if (src->load_scene(scene) != Status::kOk) return "cannot build scene";
  const size_t n = static_cast<size_t>(cfg.width) * static_cast<size_t>(cfg.height);
  std::vector<uint8_t> rgb(n * 3);
  std::vector<float> depth(n);
  std::vector<uint16_t> depth16(n);
  Frame f;
  f.rgb = rgb.data();
  f.depth = depth.data();
  FILE* frgb = std::fopen((dir + "/rgb.txt").c_str(), "w");
  FILE* fdep = std::fopen((dir + "/depth.txt").c_str(), "w");
  FILE* fass = std::fopen((dir + "/associations.txt").c_str(), "w");
  FILE* fgt = std::fopen((dir + "/groundtruth.txt").c_str(), "w");
  FILE* fk = std::fopen((dir + "/intrinsics.txt").c_str(), "w");
  auto close_all = [&] {
    for (FILE* fp : {frgb, fdep, fass, fgt, fk})
      if (fp) std::fclose(fp);
  };
  if (!frgb || !fdep || !fass || !fgt || !fk) {
    close_all();
    return "cannot write index files in " + dir;
  }
  const synthetic::Trajectory& traj = src->trajectory();
  std::fprintf(
      frgb,
      "# color images\n# deeptam render: synthetic scene %d, seed %llu, trajectory %s\n# timestamp filename\n",
      scene, static_cast<unsigned long long>(cfg.seed), synthetic::trajectory_kind_name(traj.kind));
  std::fprintf(
      fdep,
      "# depth maps\n# deeptam render: 16-bit PNG, metres = value / %.0f, 0 = invalid\n# timestamp filename\n",
      kDepthFactor);
  std::fprintf(
      fgt,
      "# ground truth trajectory\n# deeptam render: camera-to-world, exact\n# timestamp tx ty tz qx qy qz qw\n");
  const synthetic::Intrinsics& k = src->intrinsics();
  std::fprintf(
      fk,
      "# DERIVED by deeptam render (synthetic, exact pinhole, no distortion)\n"
      "# cx cy use the 0.5-centred convention of ARCHITECTURE.md 2.3 (pixel x has its centre at x + 0.5);\n"
      "# in the integer-centred (OpenCV) convention they are cx - 0.5, cy - 0.5.\n"
      "# fx fy cx cy depth_factor width height\n");
  std::fprintf(fk, "%.6f %.6f %.6f %.6f %.0f %d %d\n", k.fx, k.fy, k.cx, k.cy, kDepthFactor,
               k.width, k.height);
  stats->kinds[static_cast<int>(traj.kind)]++;
  std::string err;
  Eigen::Isometry3d prev = Eigen::Isometry3d::Identity();
  for (int i = 0; i < cfg.frames && err.empty() && stop_signal() == 0; ++i) {
    if (src->render(scene, i, &f) != Status::kOk) {
      err = "render failed";
      break;
    }
    char name[64];
    std::snprintf(name, sizeof name, "%.6f.png", f.timestamp);
    synthetic::depth_to_u16(depth.data(), n, kDepthFactor, depth16.data());
    if (synthetic::write_png_rgb8((dir + "/rgb/" + name).c_str(), rgb.data(), cfg.width, cfg.height,
                                  o.png_level, &err) != Status::kOk ||
        synthetic::write_png_gray16((dir + "/depth/" + name).c_str(), depth16.data(), cfg.width,
                                    cfg.height, o.png_level, &err) != Status::kOk) {
      break;
    }
    std::fprintf(frgb, "%.6f rgb/%s\n", f.timestamp, name);
    std::fprintf(fdep, "%.6f depth/%s\n", f.timestamp, name);
    std::fprintf(fass, "%.6f rgb/%s %.6f depth/%s\n", f.timestamp, name, f.timestamp, name);
    Eigen::Quaterniond q(f.T_c2w.linear());
    q.normalize();
    if (q.w() < 0) q.coeffs() *= -1.0;
    const Eigen::Vector3d t = f.T_c2w.translation();
    std::fprintf(fgt, "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", f.timestamp, t.x(), t.y(), t.z(),
                 q.x(), q.y(), q.z(), q.w());
    stats->add_depth(depth.data(), n);
    if (i > 0) {
      const Eigen::Isometry3d d = prev.inverse() * f.T_c2w;
      stats->trans.push_back(d.translation().norm());
      stats->rot.push_back(Eigen::AngleAxisd(d.linear()).angle() * 180.0 / M_PI);
    }
    prev = f.T_c2w;
    // The index files name only frames whose PNGs are whole on disk, whenever the run stops.
    for (FILE* fp : {frgb, fdep, fass, fgt}) std::fflush(fp);
    done->fetch_add(1, std::memory_order_relaxed);
  }
  close_all();
  return err;
}

void print_stats(const Stats& s, double fps, int frames_total, double seconds) {
  std::printf("rendered %d frames in %.1f s (%.1f frames/s including PNG encoding)\n", frames_total,
              seconds, frames_total / std::max(seconds, 1e-9));
  std::printf("trajectories: handheld %d, rotation %d, forward %d, shake %d", s.kinds[1],
              s.kinds[2], s.kinds[3], s.kinds[4]);
  if (s.kinds[5] > 0) std::printf(", still %d", s.kinds[5]);
  std::printf("\n");
  std::printf("depth histogram (%llu pixels, mean valid depth %.2f m):\n",
              static_cast<unsigned long long>(s.pixels),
              s.depth_sum / std::max<double>(1.0, static_cast<double>(s.pixels - s.depth_bins[0])));
  auto bar = [&](const char* label, uint64_t c) {
    const double frac = s.pixels ? static_cast<double>(c) / static_cast<double>(s.pixels) : 0;
    std::printf("  %-14s %6.2f%% %s\n", label, 100 * frac,
                std::string(static_cast<size_t>(frac * 60 + 0.5), '#').c_str());
  };
  bar("invalid", s.depth_bins[0]);
  char label[32];
  std::snprintf(label, sizeof label, "< %.1f m", Stats::kDepthEdges[0]);
  bar(label, s.depth_bins[1]);
  for (int b = 1; b < Stats::kDepthBins; ++b) {
    std::snprintf(label, sizeof label, "%.1f-%.1f m", Stats::kDepthEdges[b - 1],
                  Stats::kDepthEdges[b]);
    bar(label, s.depth_bins[b + 1]);
  }
  std::snprintf(label, sizeof label, ">= %.1f m", Stats::kDepthEdges[Stats::kDepthBins - 1]);
  bar(label, s.depth_bins[Stats::kDepthBins + 1]);
  std::printf("motion between consecutive frames (%zu pairs, %.1f frames/s):\n", s.trans.size(),
              fps);
  std::printf("  %-18s %8s %8s %8s %8s %8s\n", "", "mean", "median", "p90", "p99", "max");
  auto row = [&](const char* name, const std::vector<double>& v, double scale) {
    double mean = 0;
    for (double x : v) mean += x;
    mean /= static_cast<double>(std::max<size_t>(1, v.size()));
    std::printf("  %-18s %8.3f %8.3f %8.3f %8.3f %8.3f\n", name, mean * scale,
                percentile(v, 0.5) * scale, percentile(v, 0.9) * scale, percentile(v, 0.99) * scale,
                percentile(v, 1.0) * scale);
  };
  row("translation (cm)", s.trans, 100.0);
  row("rotation (deg)", s.rot, 1.0);
  row("speed (m/s)", s.trans, fps);
  row("angular (deg/s)", s.rot, fps);
  // Histogram of rotation per frame, for the tracker's pose distribution.
  const double edges[] = {0.1, 0.25, 0.5, 1.0, 2.0, 3.0, 5.0};
  std::printf("  rotation per frame:");
  size_t prev = 0;
  for (double e : edges) {
    const size_t c = static_cast<size_t>(
        std::count_if(s.rot.begin(), s.rot.end(), [&](double x) { return x < e; }));
    std::printf(" <%.2f:%.1f%%", e,
                100.0 * static_cast<double>(c - prev) /
                    static_cast<double>(std::max<size_t>(1, s.rot.size())));
    prev = c;
  }
  std::printf(" more:%.1f%%\n", 100.0 * static_cast<double>(s.rot.size() - prev) /
                                    static_cast<double>(std::max<size_t>(1, s.rot.size())));
  std::printf("  translation per frame:");
  const double tedges[] = {0.001, 0.005, 0.01, 0.02, 0.03, 0.05};
  prev = 0;
  for (double e : tedges) {
    const size_t c = static_cast<size_t>(
        std::count_if(s.trans.begin(), s.trans.end(), [&](double x) { return x < e; }));
    std::printf(" <%.1fcm:%.1f%%", e * 100,
                100.0 * static_cast<double>(c - prev) /
                    static_cast<double>(std::max<size_t>(1, s.trans.size())));
    prev = c;
  }
  std::printf(" more:%.1f%%\n", 100.0 * static_cast<double>(s.trans.size() - prev) /
                                    static_cast<double>(std::max<size_t>(1, s.trans.size())));
}

// Turbo-like colour map of t in [0, 1] (polynomial fit; near = red, far = blue).
void colour_map(double t, uint8_t* rgb) {
  t = std::clamp(1.0 - t, 0.0, 1.0);
  const double r =
      0.13572138 +
      t * (4.61539260 +
           t * (-42.66032258 + t * (132.13108234 + t * (-152.94239396 + t * 59.28637943))));
  const double g =
      0.09140261 +
      t * (2.19418839 + t * (4.84296658 + t * (-14.18503333 + t * (4.27729857 + t * 2.82956604))));
  const double b =
      0.10667330 +
      t * (12.64194608 +
           t * (-60.58204836 + t * (110.36276771 + t * (-89.90310912 + t * 27.34824973))));
  rgb[0] = static_cast<uint8_t>(std::clamp(r * 255.0 + 0.5, 0.0, 255.0));
  rgb[1] = static_cast<uint8_t>(std::clamp(g * 255.0 + 0.5, 0.0, 255.0));
  rgb[2] = static_cast<uint8_t>(std::clamp(b * 255.0 + 0.5, 0.0, 255.0));
}

// One cell per (scene, frame): the colour image and its depth (log scale 0.4-10 m, black =
// invalid) side by side. Frames are taken at 0 and the middle of each scene.
Status write_contact_sheet(const SyntheticConfig& cfg, const TextureLibrary* lib,
                           const RenderCliOptions& o) {
  SyntheticSource src;
  DEEPTAM_RETURN_IF_ERROR(src.open(cfg, lib));
  const int W = cfg.width, H = cfg.height, gap = 4;
  const int cells = cfg.scenes * 2;
  const int cols = std::max(1, o.sheet_columns);
  const int rows = (cells + cols - 1) / cols;
  const int cw = 2 * W + gap, ch = H + gap;
  const int SW = cols * cw + gap, SH = rows * ch + gap;
  std::vector<uint8_t> sheet(static_cast<size_t>(SW) * static_cast<size_t>(SH) * 3, 255);
  const size_t n = static_cast<size_t>(W) * static_cast<size_t>(H);
  std::vector<uint8_t> rgb(n * 3);
  std::vector<float> depth(n);
  Frame f;
  f.rgb = rgb.data();
  f.depth = depth.data();
  for (int c = 0; c < cells; ++c) {
    const int scene = c / 2, index = (c % 2) ? cfg.frames / 2 : 0;
    DEEPTAM_RETURN_IF_ERROR(src.render(scene, index, &f));
    const int ox = gap + (c % cols) * cw, oy = gap + (c / cols) * ch;
    for (int y = 0; y < H; ++y) {
      for (int x = 0; x < W; ++x) {
        const size_t p = static_cast<size_t>(y) * static_cast<size_t>(W) + static_cast<size_t>(x);
        uint8_t* a = &sheet[3 * (static_cast<size_t>(oy + y) * static_cast<size_t>(SW) +
                                 static_cast<size_t>(ox + x))];
        std::memcpy(a, &rgb[3 * p], 3);
        uint8_t* b = a + 3 * static_cast<size_t>(W);
        const double z = depth[p];
        if (z > 0) {
          colour_map(std::log(std::clamp(z, 0.4, 10.0) / 0.4) / std::log(25.0), b);
        } else {
          b[0] = b[1] = b[2] = 0;
        }
      }
    }
  }
  if (synthetic::write_png_rgb8(o.contact_sheet.c_str(), sheet.data(), SW, SH, 6) != Status::kOk) {
    std::fprintf(stderr, "deeptam render: cannot write %s\n", o.contact_sheet.c_str());
    return Status::kDeviceError;
  }
  std::printf("wrote %s (%dx%d, %d scenes)\n", o.contact_sheet.c_str(), SW, SH, cfg.scenes);
  return Status::kOk;
}

// `cfg` is made from the options by the command (which refuses options that cannot run). A stop
// (SIGINT, SIGTERM) is printed and returns kOk; the command exits with 128 + the signal.
Status run_render(const RenderCliOptions& o, SyntheticConfig cfg) {
  const int threads = o.threads > 0
                          ? o.threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int workers = std::max(1, std::min(threads, cfg.scenes));
  cfg.threads = std::max(1, threads / workers);

  TextureLibrary lib;
  int skipped = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const Status built = SyntheticSource::build_textures(cfg, &lib, &skipped);
  if (built != Status::kOk) {
    std::fprintf(stderr, "deeptam render: invalid options or unreadable --textures folder '%s'\n",
                 o.set.textures.c_str());
    return built;
  }
  if (!o.quiet) {
    std::fprintf(stderr, "textures: %d procedural, %d photos%s (%d unreadable)\n",
                 lib.size() - lib.photo_count(), lib.photo_count(),
                 o.set.textures.empty() ? "" : (" from " + o.set.textures).c_str(), skipped);
  }
  if (!o.contact_sheet.empty()) return write_contact_sheet(cfg, &lib, o);
  if (!make_dirs(o.out)) {
    std::fprintf(stderr, "deeptam render: cannot create '%s'\n", o.out.c_str());
    return Status::kDeviceError;
  }

  install_stop_handler();  // SIGINT / SIGTERM: finish the frames in hand, close the index files
  std::atomic<int> next_scene{0};
  std::atomic<int> done{0};
  std::vector<Stats> stats(static_cast<size_t>(cfg.scenes));
  std::vector<std::string> errors(static_cast<size_t>(cfg.scenes));
  std::vector<std::thread> pool;
  for (int w = 0; w < workers; ++w) {
    pool.emplace_back([&] {
      SyntheticSource src;
      if (src.open(cfg, &lib) != Status::kOk) return;
      for (int s; stop_signal() == 0 && (s = next_scene.fetch_add(1)) < cfg.scenes;) {
        errors[static_cast<size_t>(s)] =
            render_scene(&src, s, o, &done, &stats[static_cast<size_t>(s)]);
      }
    });
  }
  const int total = cfg.scenes * cfg.frames;
  // The reporter redraws only unfinished counts; the final line is drawn once after the join.
  auto progress = [&](bool final_line) {
    const int d = done.load();
    if (!final_line && d >= total) return;
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double rate = d / std::max(secs, 1e-9);
    char detail[64];
    std::snprintf(detail, sizeof(detail), "frames  %.1f frames/s  ETA %.0f s", rate,
                  rate > 0 ? (total - d) / rate : 0.0);
    progress_bar("render", d, total, detail);
    if (final_line && d < total)
      std::fprintf(stderr, "\nrender     %d/%d frames written\n", d, total);
  };
  std::atomic<bool> finished{false};
  std::thread reporter([&] {
    while (!finished.load()) {
      if (!o.quiet) progress(false);
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
  });
  for (std::thread& t : pool) t.join();
  finished.store(true);
  reporter.join();
  if (!o.quiet) progress(true);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  Stats all;
  int failures = 0;
  for (int s = 0; s < cfg.scenes; ++s) {
    if (!errors[static_cast<size_t>(s)].empty()) {
      std::fprintf(stderr, "deeptam render: scene %d: %s\n", s,
                   errors[static_cast<size_t>(s)].c_str());
      ++failures;
    }
    all.merge(stats[static_cast<size_t>(s)]);
  }
  print_stats(all, o.set.fps, done.load(), secs);
  if (failures) return Status::kDeviceError;
  stopped_exit("deeptam render", "after " + std::to_string(done.load()) +
                                     " frames; each scene's index files list the frames written");
  return Status::kOk;
}

}  // namespace

void add_render_command(CLI::App& app) {
  auto opt = std::make_shared<RenderCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "render", "Render synthetic RGB-D sequences (TUM RGB-D layout) with exact depth and poses");
  cmd->add_option("--out", opt->out, "Output folder (one scene_NNNN folder per scene)");
  cmd->add_option("--scenes", opt->set.scenes, "Number of scenes (sequences)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--frames", opt->set.frames, "Frames per scene")->check(CLI::NonNegativeNumber);
  cmd->add_option("--size", opt->set.size,
                  "Image size WxH (default intrinsics: the canonical ones at this size)");
  cmd->add_option("--seed", opt->set.seed,
                  "Seed: the output is a pure function of it (and --textures)");
  cmd->add_option("--textures", opt->set.textures,
                  "Folder of photo textures (png/jpg), read at run time");
  cmd->add_option("--threads", opt->threads, "Threads (0 = all cores); does not change the output");
  cmd->add_option("--intrinsics", opt->set.intrinsics,
                  "fx,fy,cx,cy in pixels (0.5-centred); default canonical");
  cmd->add_option(
      "--trajectory", opt->set.trajectory,
      "mixed, handheld, rotation, forward, shake or still (standing still; never in mixed)");
  cmd->add_option("--fps", opt->set.fps,
                  "Frame rate (timestamps; lower = larger motion per frame)");
  cmd->add_option("--max-speed", opt->set.max_speed, "Translation speed limit, m/s");
  cmd->add_option("--max-angular", opt->set.max_angular, "Rotation speed limit, deg/s");
  cmd->add_flag(
      "--exact-limits", opt->set.exact_limits,
      "Move at --max-speed and --max-angular (default: a random share of them per scene)");
  cmd->add_option("--shake", opt->set.shake, "Shake amplitude scale (0 = none)");
  cmd->add_option("--exposure-variation", opt->set.exposure_variation,
                  "Relative std of auto-exposure wander");
  cmd->add_flag("--no-mipmap", opt->set.no_mipmap, "Bilinear sampling of level 0 only");
  cmd->add_flag("--no-shading", opt->set.no_shading, "Albedo only (no lighting)");
  cmd->add_flag("--clean", opt->set.clean,
                "No colour sensor effects (noise, vignetting, exposure)");
  cmd->add_option("--vignetting", opt->set.vignetting, "Relative corner fall-off");
  cmd->add_option("--read-noise", opt->set.read_noise, "Additive noise std, u8 units");
  cmd->add_option("--shot-noise", opt->set.shot_noise, "Signal-dependent noise variance factor");
  cmd->add_flag("--depth-noise", opt->set.depth_noise,
                "Kinect-like depth noise and disparity quantisation");
  cmd->add_flag("--depth-holes", opt->set.depth_holes,
                "Kinect-like depth holes (edges, grazing angles, dropouts)");
  cmd->add_option("--sensor", opt->set.sensor,
                  "Depth sensor model: exact, structured-light (Kinect v1), tof "
                  "(flying pixels, dark-surface holes, bias), active-stereo "
                  "(holes without texture, z^2 noise); docs/renderer.md")
      ->capture_default_str();
  cmd->add_option("--depth-hole-fraction", opt->set.depth_hole_fraction,
                  "Expected share of blob-shaped depth dropouts, [0, 0.95]")
      ->capture_default_str();
  cmd->add_option("--depth-shift", opt->set.depth_shift,
                  "Colour-depth misregistration DX,DY in pixels (default: the sensor's)");
  cmd->add_option("--min-depth", opt->set.min_depth,
                  "Depth below this is invalid (0 = the sensor's; exact: no limit)");
  cmd->add_option("--max-depth", opt->set.max_depth,
                  "Depth above this is invalid (0 = the sensor's; exact: no limit)");
  cmd->add_option("--motion-blur", opt->set.motion_blur,
                  "Motion blur: exposure as a fraction of the frame interval (0 = off)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--blur-samples", opt->set.blur_samples,
                  "Sub-frame renders averaged per frame with --motion-blur")
      ->check(CLI::Range(2, 64));
  cmd->add_flag("--ao", opt->set.ao,
                "Screen-space ambient occlusion (darkens creases and corners)");
  cmd->add_option("--supersample", opt->set.supersample,
                  "Edge anti-aliasing: SxS colour samples per pixel (1 = off)")
      ->check(CLI::Range(1, 4));
  cmd->add_option("--png-level", opt->png_level, "zlib level for PNG output")
      ->check(CLI::Range(0, 9));
  cmd->add_flag("--quiet", opt->quiet, "No progress bar");
  cmd->add_option("--contact-sheet", opt->contact_sheet,
                  "Write a PNG of frames and depth maps of each scene instead of a dataset");
  cmd->add_option("--sheet-columns", opt->sheet_columns, "Cells per row of the contact sheet");
  // Exit codes: 2 for options that cannot run, 1 when rendering or writing fails.
  cmd->callback([opt] {
    SyntheticConfig cfg;
    std::string error;
    if (synthetic::make_config(opt->set, &cfg, &error) != Status::kOk) {
      std::fprintf(stderr, "deeptam render: %s\n", error.c_str());
      throw CLI::RuntimeError(2);
    }
    if (opt->contact_sheet.empty() && opt->out.empty()) {
      std::fprintf(stderr, "deeptam render: --out is required\n");
      throw CLI::RuntimeError(2);
    }
    if (run_render(*opt, cfg) != Status::kOk) throw CLI::RuntimeError(1);
    if (stop_signal() != 0) throw CLI::RuntimeError(stop_exit_code(stop_signal()));
  });
}

}  // namespace cli
}  // namespace deeptam
