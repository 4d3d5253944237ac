// deeptam simulate: host simulation of a Cortex-A board running the full loop on a sequence.
//
//   deeptam simulate --board cortex-a76|cortex-a72|cortex-a55 [--cores N] [--mem MB]
//                    --sequence DIR [--frames A:B] [--model DIR] [--json]
//
// 1. Memory: the six int8 models (weights) plus DeepTamSystem::required_arena_bytes() for the
//    board's kernel set must fit --mem (default: the board's budget, host/perf_model/perf_model.cc).
//    Without the NEON kernels in this build (an x86 host) their workspaces count as the
//    reference kernels' (the output says so).
// 2. Pipeline: the real DeepTamSystem (tracking, keyframes, mapping) runs on the host with the
//    host's best int8 path (avx512vnni / avx2 / sse41 / neon_dot / ...). Every int8 path is
//    bit-exact with the reference and so with the board's NEON path (tests/kernels), so the
//    poses are the board's.
// 3. Time: each processed frame costs the projected tracking time of the loaded models on the
//    board (host/perf_model/perf_model.h), plus, when it mapped a keyframe, the projected fixed band +
//    narrow-band iterations + refinement + the cost volumes the mapper actually built. With
//    --cores >= 2 mapping runs on its own core and only tracking occupies the frame timeline.
// 4. Real time: frames arrive at --camera-hz (30); a frame that arrives while the board is
//    still busy is dropped (the system never sees it). Each dropped frame's pose is the last
//    estimate (what an application would have), and the trajectory with those held poses is
//    evaluated against the ground truth (TUM ATE / RPE, host/eval/trajectory_eval).
//
// Without --model, random-weight int8 models at the edge configuration are built (calibrated on
// uniform random inputs): the timing and memory figures are the edge model's, the accuracy is
// meaningless (there is no trained model yet) and is printed as it is.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "host/perf_model/perf_model.h"
#include "deeptam/dispatch.h"
#include "deeptam/mapping/mapper.h"
#include "deeptam/model_stats.h"
#include "deeptam/system/deeptam_system.h"
#include "host/dataset/dataset_source.h"
#include "host/dataset/trajectory.h"
#include "host/eval/trajectory_eval.h"
#include "quant/calibrate.h"
#include "quant/deeptam_graphs.h"
#include "quant/quantize.h"
#include "ports/capture/calibration.h"
#include "cli/commands.h"
#include "cli/mapped_file.h"
#include "cli/sequence_helpers.h"
#include "cli/stop_signal.h"
#include "cli/threads_option.h"

namespace deeptam {
namespace cli {
namespace {

constexpr const char* kTool = "deeptam simulate";
constexpr int kNets = 6;
const char* const kArch[kNets] = {"tracking1",  "tracking2",  "tracking3",
                                  "mapping_fb", "mapping_nb", "mapping_refine"};

struct SimulateOptions {
  std::string board, sequence, frames, model, isa, layout = "auto", intrinsics, out;
  int cores = 1;
  int threads = 0;    // --threads: host threads of the replay (0 = the cores available)
  double mem_mb = 0;  // 0: the board's budget
  double camera_hz = 30;
  double depth_factor = 0;
  bool json = false, quiet = false, sensor_depth_all = false;
  perf::EdgeConfig edge;  // the random models' configuration (without --model)
};

int fail(const char* what, const std::string& msg) {
  std::fprintf(stderr, "%s: %s: %s\n", kTool, what, msg.c_str());
  return 1;
}

std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char b[40];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string json_str(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o + "\"";
}

int meta_int(const ModelView& m, const char* key, int fallback) {
  const char* v = m.meta(key);
  return v != nullptr ? std::atoi(v) : fallback;
}

// A random-weight float graph of `arch` at e's configuration, calibrated on one sample of
// uniform random inputs and quantized to int8 (a stand-in while no trained model ships).
int random_int8_model(const std::string& arch, const perf::EdgeConfig& e, quant::ModelBlob* out) {
  quant::NetConfig cfg;
  cfg.arch = arch;
  cfg.width = e.width;
  cfg.labels = e.labels;
  quant::DtqWriter w;
  quant::ModelBlob fblob;
  std::string error;
  ModelView fm;
  quant::Graph g;
  if (quant::build_network(cfg, quant::random_weights(1), &w, &error) != Status::kOk ||
      fblob.assign(w, &error) != Status::kOk) {
    return fail(arch.c_str(), error);
  }
  if (ModelView::parse(fblob.data(), fblob.size(), &fm) != Status::kOk ||
      quant::graph_from_model(fm, &g, &error) != Status::kOk) {
    return fail(arch.c_str(), "cannot read the random graph back: " + error);
  }
  std::mt19937 rng(7);
  quant::CalibSample s;
  for (int32_t id : g.inputs) {
    const quant::GraphTensor& t = g.tensors[static_cast<size_t>(id)];
    // Images in [-0.5, 0.5], cost volumes in [0, 1], inverse depths in (0, 2].
    const bool depth = t.name.find("depth") != std::string::npos || t.name == "d_prev";
    std::uniform_real_distribution<float> u(depth ? 0.05f : -0.5f, depth ? 2.0f : 1.0f);
    std::vector<float> v(static_cast<size_t>(t.elements()));
    for (float& x : v) x = u(rng);
    s.inputs[t.name] = std::move(v);
  }
  quant::Calibration cal;
  quant::QuantizedModel qm;
  quant::DtqWriter qw;
  if (quant::calibrate(g, {s}, {}, &cal, &error) != Status::kOk ||
      quant::quantize_model(g, cal, {}, &qm, &error) != Status::kOk ||
      quant::graph_to_writer(qm.graph, &qw, &error) != Status::kOk ||
      out->assign(qw, &error) != Status::kOk) {
    return fail(arch.c_str(), "random int8 model: " + error);
  }
  return 0;
}

int simulate(const SimulateOptions& o) {
  const perf::Board* board = perf::find_board(o.board);
  if (board == nullptr) {
    return fail("--board", "unknown board '" + o.board + "' (" + perf::board_names() + ")");
  }
  if (o.cores < 1) return fail("--cores", "must be >= 1");
  if (!(o.camera_hz > 0)) return fail("--camera-hz", "must be > 0");
  // ---- models ----
  MappedFile files[kNets];
  quant::ModelBlob blobs[kNets];
  ModelView views[kNets];
  size_t weights_bytes = 0;
  std::string model_desc;
  for (int i = 0; i < kNets; ++i) {
    const void* data = nullptr;
    size_t size = 0;
    std::string error;
    if (!o.model.empty()) {
      if (files[i].open(o.model + "/" + kArch[i] + ".dtq", &error) != Status::kOk) {
        return fail("model", error);
      }
      data = files[i].data();
      size = files[i].size();
    } else {
      if (!o.quiet) std::fprintf(stderr, "%s: building random int8 %s...\n", kTool, kArch[i]);
      if (random_int8_model(kArch[i], o.edge, &blobs[i]) != 0) return 1;
      data = blobs[i].data();
      size = blobs[i].size();
    }
    ErrorInfo err;
    if (ModelView::parse(data, size, &views[i], &err) != Status::kOk) {
      return fail(kArch[i], err.message());
    }
    weights_bytes += size;
  }
  model_desc = !o.model.empty()
                   ? o.model
                   : "random int8 weights (no trained model yet), width " + num(o.edge.width) +
                         ", " + std::to_string(o.edge.labels) + " labels";

  // ---- system options (as deeptam run's full loop) ----
  system::SystemOptions sopt;
  std::string error;
  if (!engine_isa_from(o.isa, &sopt.tracker.engine, &error)) return fail("options", error);
  if (!set_engine_threads(o.threads, &sopt.tracker.engine, &error)) return fail("--threads", error);
  sopt.mapper.engine = sopt.tracker.engine;
  sopt.mapper.cost_volume.labels = meta_int(views[3], "labels", 32);
  sopt.mapper.cost_volume.frames = mapping::kReferenceKeepFrames;
  sopt.nb_iterations = o.edge.nb_iterations;
  sopt.sensor_depth_for_all_keyframes = o.sensor_depth_all;
  sopt.tracker.iterations = o.edge.iterations;

  // ---- memory fit on the board's kernel set ----
  const KernelTable& kernels = default_kernels();
  IsaSet board_isa = IsaSet::of(Isa::kReference).with(Isa::kNeon);
  if (board->loops.isa == Isa::kNeonDot) board_isa = board_isa.with(Isa::kNeonDot);
  size_t arena_bytes = 0;
  ErrorInfo err;
  if (system::DeepTamSystem::required_arena_bytes(views, views + 3, kernels, board_isa, sopt,
                                                  &arena_bytes, &err) != Status::kOk) {
    return fail("model", err.message());
  }
  const bool board_kernels_here =
      (kernels.compiled.bits() & board_isa.bits()) == board_isa.bits();
  const double budget_mb = o.mem_mb > 0 ? o.mem_mb : static_cast<double>(board->budget_mb);
  const double need_mb = static_cast<double>(weights_bytes + arena_bytes) / (1024.0 * 1024.0);
  const bool fits = need_mb <= budget_mb;

  // ---- projected network times of the loaded models ----
  perf::NetProjection nets[kNets];
  for (int i = 0; i < kNets; ++i) {
    if (perf::project_model(kArch[i], views[i], /*as_int8=*/false, *board, &nets[i], &error) !=
        Status::kOk) {
      return fail(kArch[i], error);
    }
  }
  const perf::TrackingProjection tracking = perf::project_tracking(
      nets, *board, sopt.tracker.width, sopt.tracker.height, sopt.tracker.iterations);
  const mapping::CostVolumeConfig& cvc = sopt.mapper.cost_volume;
  // The nominal keyframe (full FIFO, int8 cost volumes), for when the run maps none.
  const perf::KeyframeProjection nominal_kf = perf::project_keyframe(
      nets[3], nets[4], nets[5], *board, sopt.nb_iterations, 1 + 2 * sopt.nb_iterations,
      cvc.labels, sopt.tracker.width, sopt.tracker.height, cvc.frames);

  auto print_fit = [&]() {
    std::fprintf(stderr,
                 "%s: %s: weights %.1f MiB + arena %.1f MiB = %.1f MiB of a %.0f MiB budget: %s\n",
                 kTool, board->name, static_cast<double>(weights_bytes) / 1048576.0,
                 static_cast<double>(arena_bytes) / 1048576.0, need_mb, budget_mb,
                 fits ? "fits" : "DOES NOT FIT");
  };
  if (!fits) {
    print_fit();
    std::fprintf(stderr, "%s: the models and arena need %.1f MiB but --mem allows %.0f MiB; not "
                         "running the sequence\n",
                 kTool, need_mb, budget_mb);
    if (o.json) {
      std::printf("{\"board\": \"%s\", \"fits_memory\": false, \"weights_bytes\": %zu, "
                  "\"arena_bytes\": %zu, \"mem_budget_mb\": %s, \"projected_tracking_fps\": null, "
                  "\"projected_keyframe_ms\": %s, \"dropped_frames\": 0, \"frames\": 0}\n",
                  board->name, weights_bytes, arena_bytes, num(budget_mb).c_str(),
                  num(nominal_kf.ms).c_str());
    }
    return 1;
  }

  // ---- sequence ----
  dataset::DatasetOptions dopt;
  if (!dataset::parse_frame_range(o.frames, &dopt.range, &error)) {
    return fail("--frames", error);
  }
  if (!dataset::parse_layout(o.layout, &dopt.layout)) {
    return fail("--layout", "unknown layout '" + o.layout + "' (auto, tum, 7scenes)");
  }
  dopt.intrinsics_file = o.intrinsics;
  dopt.depth_factor = o.depth_factor;
  dataset::DatasetSource src;
  if (src.open(o.sequence, dopt) != Status::kOk) return fail("sequence", src.last_error());
  const capture::SourceInfo& info = src.info();
  const int W = sopt.tracker.width, H = sopt.tracker.height;
  CanonicalFrames canon;
  canon.tool = kTool;
  if (canon.init(capture::camera_calibration(info.calibration), sopt.tracker.intrinsics, W, H) != 0) {
    return 1;
  }
  auto src_rgb = aligned_array<uint8_t>(info.rgb_bytes());
  auto src_depth = aligned_array<float>(info.depth_elements());
  capture::Frame frame;
  bind_frame_buffers(info, src_rgb.get(), src_depth.get(), &frame);

  std::unique_ptr<system::DeepTamSystem> sys(new system::DeepTamSystem);
  std::unique_ptr<uint8_t, AlignedFree> arena;
  size_t host_arena = 0;
  bool initialised = false;
  perf::RealTimeReplay replay(o.camera_hz);
  double mapping_busy_until = 0;  // --cores >= 2: the mapping core's timeline
  int64_t mappings = 0, mapping_overlaps = 0, failures = 0, lost = 0, tracked = 0;
  double kf_ms_sum = 0, kf_ms_max = 0;
  std::string host_kernel;
  dataset::List<dataset::StampedPose> gt, est;
  bool have_estimate = false;
  geometry::Se3 last_pose;
  const SteadyClock::time_point t_start = SteadyClock::now();
  const double period_ms = 1000.0 / o.camera_hz;
  install_stop_handler();  // SIGINT / SIGTERM: the figures of the frames simulated so far
  for (int64_t n = 0;; ++n) {
    if (stop_signal() != 0) break;
    if (src.next(&frame) != Status::kOk) return fail("sequence", src.last_error());
    if (frame.end_of_stream) break;
    if (frame.has_pose) {
      geometry::Se3 T;
      T.R = frame.T_w2c.linear();
      T.t = frame.T_w2c.translation();
      gt.push_back(stamped_pose(frame.timestamp, T));
    }
    if (!replay.arrives(n)) {
      // Dropped: the application still reports its last pose for this frame.
      if (have_estimate) est.push_back(stamped_pose(frame.timestamp, last_pose));
      continue;
    }
    if (!initialised) {
      if (frame.has_pose) {
        sopt.init_pose.R = frame.T_w2c.linear();
        sopt.init_pose.t = frame.T_w2c.translation();
      }
      if (system::DeepTamSystem::required_arena_bytes(views, views + 3, kernels,
                                                      kernels.runnable, sopt, &host_arena,
                                                      &err) != Status::kOk) {
        return fail("model", err.message());
      }
      arena = aligned_array<uint8_t>(host_arena);
      if (sys->init(views, views + 3, kernels, ByteSpan{arena.get(), host_arena}, sopt) !=
          Status::kOk) {
        return fail("system", sys->last_error().message());
      }
      const Engine* e = sys->tracker().engine(1);
      for (int32_t op = 0; e != nullptr && op < e->num_ops(); ++op) {
        if (std::strstr(e->kernel_name(op), "conv2d_s8") != nullptr) {
          host_kernel = e->kernel_name(op);
          break;
        }
      }
      initialised = true;
    }
    const float* sensor = nullptr;
    if (canon.resample(frame, true, &sensor) != 0) return 1;
    system::SystemFrameResult fr;
    if (sys->feed_frame(canon.rgb.data(), sensor, &fr) != Status::kOk) {
      return fail("system", sys->last_error().message());
    }
    // Projected board time of this frame: tracking (again for each re-tracking attempt after a
    // failure), plus the keyframe mapping when it ran now.
    double ms = fr.tracked ? tracking.ms : 0.0;
    if (fr.tracking_failed) ms += tracking.ms;
    tracked += fr.tracked ? 1 : 0;
    failures += fr.tracking_failed ? 1 : 0;
    lost += fr.lost ? 1 : 0;
    if (fr.keyframe_mapped) {
      const mapping::MapperStats& st = sys->mapper().stats();
      const perf::KeyframeProjection kf = perf::project_keyframe(
          nets[3], nets[4], nets[5], *board, st.nb_iterations, st.cost_volume_calls, cvc.labels,
          cvc.cv_width(), cvc.cv_height(), st.frames_used);
      ++mappings;
      kf_ms_sum += kf.ms;
      kf_ms_max = std::max(kf_ms_max, kf.ms);
      if (o.cores >= 2) {
        const double now = static_cast<double>(n) * period_ms;
        if (now < mapping_busy_until) ++mapping_overlaps;  // would have waited for the core
        mapping_busy_until = std::max(now, mapping_busy_until) + kf.ms;
      } else {
        ms += kf.ms;
      }
    }
    replay.processed(ms);
    last_pose = fr.world_to_camera;
    have_estimate = true;
    est.push_back(stamped_pose(frame.timestamp, last_pose));
    if (!o.quiet) {
      std::fprintf(stderr, "\rframe %lld  processed %lld  dropped %lld  keyframes %d  mapped %lld   ",
                   static_cast<long long>(n + 1), static_cast<long long>(replay.processed_frames()),
                   static_cast<long long>(replay.dropped()), fr.keyframes,
                   static_cast<long long>(mappings));
    }
  }
  if (!o.quiet) std::fprintf(stderr, "\n");
  const double host_s = ms_since(t_start) / 1000.0;
  if (replay.frames() == 0) return fail("sequence", "no frames in the range");

  // ---- accuracy with the held poses of dropped frames ----
  eval::EvalResult ev;
  bool have_eval = false;
  std::string eval_note;
  if (gt.size() >= 2 && est.size() >= 2) {
    have_eval = eval::evaluate_trajectory(gt, est, eval::EvalOptions(),
                                                      &ev, &eval_note) == Status::kOk;
  } else {
    eval_note = "the sequence has no ground truth";
  }
  if (!o.out.empty()) {
    if (dataset::write_tum_trajectory(o.out, est.data(), est.size(), &error) !=
        Status::kOk) {
      return fail("--trajectory", error);
    }
  }
  const double keyframe_ms = mappings > 0 ? kf_ms_sum / static_cast<double>(mappings) : nominal_kf.ms;
  const double tracking_fps = replay.fps();
  const char* path = isa_name(board->loops.isa);
  if (o.json) {
    std::string js = "{";
    js += "\"board\": " + json_str(board->name);
    js += ", \"example\": " + json_str(board->example);
    js += ", \"cores\": " + std::to_string(o.cores);
    js += ", \"board_path\": " + json_str(path);
    js += ", \"host_kernel\": " + json_str(host_kernel);
    js += ", \"model\": " + json_str(model_desc);
    js += std::string(", \"fits_memory\": ") + (fits ? "true" : "false");
    js += ", \"weights_bytes\": " + std::to_string(weights_bytes);
    js += ", \"arena_bytes\": " + std::to_string(arena_bytes);
    js += ", \"mem_budget_mb\": " + num(budget_mb);
    js += ", \"projected_tracking_ms\": " + num(tracking.ms);
    js += ", \"projected_tracking_fps\": " + num(tracking_fps);
    js += ", \"projected_keyframe_ms\": " + num(keyframe_ms);
    js += ", \"projected_keyframe_ms_max\": " + num(mappings > 0 ? kf_ms_max : nominal_kf.ms);
    js += ", \"keyframes\": " + std::to_string(sys->keyframes());
    js += ", \"keyframes_mapped\": " + std::to_string(mappings);
    js += ", \"mapping_overlaps\": " + std::to_string(mapping_overlaps);
    js += ", \"latency_ms_mean\": " + num(replay.mean_latency_ms());
    js += ", \"latency_ms_max\": " + num(replay.max_latency_ms());
    js += ", \"frames\": " + std::to_string(replay.frames());
    js += ", \"processed_frames\": " + std::to_string(replay.processed_frames());
    js += ", \"dropped_frames\": " + std::to_string(replay.dropped());
    js += ", \"tracking_failures\": " + std::to_string(failures);
    js += ", \"lost\": " + std::to_string(lost);
    if (have_eval) {
      js += ", \"ate_rmse_m\": " + num(ev.ate.error.rmse);
      // RPE over 1 s needs a sequence longer than 1 s (null: no pair).
      const bool rpe = ev.rpe_second.trans.count > 0;
      js += ", \"rpe_1s_trans_rmse_m\": " + (rpe ? num(ev.rpe_second.trans.rmse) : "null");
      js += ", \"rpe_1s_rot_rmse_deg\": " + (rpe ? num(ev.rpe_second.rot_deg.rmse) : "null");
      js += ", \"drift_m_per_s\": " + (rpe ? num(ev.drift_m_per_s) : "null");
      js += ", \"rpe_1frame_trans_rmse_m\": " + num(ev.rpe_frame.trans.rmse);
    } else {
      js += ", \"accuracy\": null, \"accuracy_note\": " + json_str(eval_note);
    }
    js += ", \"host_seconds\": " + num(host_s);
    js += std::string(", \"status\": ") + (stop_signal() ? "\"interrupted\"" : "\"complete\"");
    std::printf("%s}\n", js.c_str());
    return stopped_exit("deeptam simulate", "after " + std::to_string(replay.frames()) +
                                                " frames; the figures cover those frames");
  }
  print_fit();
  if (!board_kernels_here) {
    std::printf("note: this build has no NEON kernels; the arena counts their workspaces as the "
                "reference kernels'\n");
  }
  std::printf("board %s (%s), %d core(s), board path %s; host ran %s (bit-exact with it)\n",
              board->name, board->example, o.cores, path, host_kernel.c_str());
  std::printf("model: %s\n", model_desc.c_str());
  std::printf("memory: weights %zu B + arena %zu B = %.1f MiB of %.0f MiB: %s\n", weights_bytes,
              arena_bytes, need_mb, budget_mb, fits ? "fits" : "DOES NOT FIT");
  std::printf("projected: tracking frame %.1f ms (%.1f fps max), keyframe mapped %.0f ms "
              "(mean of the %lld mapped of %d keyframes; nominal %.0f ms)\n",
              tracking.ms, tracking.ms > 0 ? 1000.0 / tracking.ms : 0.0, keyframe_ms,
              static_cast<long long>(mappings), sys->keyframes(), nominal_kf.ms);
  std::printf("real time at %.0f Hz: %lld frames, %lld processed, %lld dropped; %.1f fps; "
              "latency mean %.1f ms, max %.1f ms%s\n",
              o.camera_hz, static_cast<long long>(replay.frames()),
              static_cast<long long>(replay.processed_frames()),
              static_cast<long long>(replay.dropped()), tracking_fps, replay.mean_latency_ms(),
              replay.max_latency_ms(),
              o.cores >= 2 ? (", mapping on its own core (" + std::to_string(mapping_overlaps) +
                              " mappings waited for it)")
                                 .c_str()
                           : "");
  if (have_eval) {
    std::printf("accuracy (TUM, dropped frames hold the last pose): ATE RMSE %.3f m, RPE 1 s "
                "%.3f m / %.2f deg RMSE (%zu pairs), drift %.3f m/s, RPE 1 frame %.4f m; %lld "
                "tracking failures, %lld lost\n",
                ev.ate.error.rmse, ev.rpe_second.trans.rmse, ev.rpe_second.rot_deg.rmse,
                ev.rpe_second.trans.count, ev.drift_m_per_s, ev.rpe_frame.trans.rmse,
                static_cast<long long>(failures), static_cast<long long>(lost));
  } else {
    std::printf("accuracy: not evaluated (%s)\n", eval_note.c_str());
  }
  std::printf("host time %.1f s\n", host_s);
  return stopped_exit("deeptam simulate", "after " + std::to_string(replay.frames()) +
                                              " frames; the figures cover those frames");
}

}  // namespace

void add_simulate_command(CLI::App& app) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "simulate", "Host simulation of a Cortex-A board: memory fit, projected time, real-time "
                  "replay with drops, accuracy");
  cmd->add_option("--board", o->board, perf::board_names())->required();
  cmd->add_option("--cores", o->cores, "Cores: with 2 or more, mapping runs on its own core")
      ->capture_default_str();
  cmd->add_option("--mem", o->mem_mb, "Memory budget in MiB (default: the board's)");
  cmd->add_option("--sequence", o->sequence, "Sequence folder (TUM RGB-D or 7-Scenes)")->required();
  cmd->add_option("--frames", o->frames, "Inclusive 0-based range A:B in rgb.txt order");
  cmd->add_option("--model", o->model,
                  "Folder with the six int8 .dtq models (default: random int8 models at the edge "
                  "configuration)");
  cmd->add_option("--model-width", o->edge.width, "Without --model: width multiplier")
      ->capture_default_str();
  cmd->add_option("--model-labels", o->edge.labels, "Without --model: depth labels")
      ->capture_default_str();
  cmd->add_option("--nb-iterations", o->edge.nb_iterations, "Narrow-band iterations per mapping")
      ->capture_default_str()
      ->check(CLI::Range(0, mapping::kMaxNarrowBandIterations));
  cmd->add_option("--camera-hz", o->camera_hz, "Camera rate of the replay")->capture_default_str();
  cmd->add_option("--isa", o->isa, "Host kernel path (default: the best bit-exact one)");
  cmd->add_option("--threads", o->threads, std::string(kThreadsHelp) + " (on this host)")
      ->capture_default_str();
  cmd->add_option("--layout", o->layout, "auto | tum | 7scenes")->capture_default_str();
  cmd->add_option("--intrinsics", o->intrinsics, "Calibration file (as deeptam run)");
  cmd->add_option("--depth-factor", o->depth_factor, "u16 depth / factor = metres");
  cmd->add_flag("--sensor-depth-keyframes", o->sensor_depth_all,
                "Every keyframe with sensor depth takes it (no mapping)");
  cmd->add_option("--trajectory", o->out, "Write the replayed trajectory (TUM) here");
  cmd->add_flag("--json", o->json, "Print one JSON object");
  cmd->add_flag("--quiet", o->quiet, "No progress line");
  cmd->callback([o] {
    const int rc = simulate(*o);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace cli
}  // namespace deeptam
