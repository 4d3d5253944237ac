// deeptam simulate: host simulation of a Cortex-A board running the full loop on a sequence.
//
//   deeptam simulate --board cortex-a76|cortex-a72|cortex-a55 [--cores N] [--tracking-cores K]
//                    [--mem MB] --sequence DIR [--frames A:B] [--model NAME|DIR|random] [--json]
//
// 1. Memory: the int8 models (weights) plus DeepTamSystem::required_arena_bytes() for the
//    board's kernel set must fit --mem (default: the board's budget,
//    host/perf_model/perf_model.cc).
//    Without the NEON kernels in this build (an x86 host) their workspaces count as the
//    reference kernels' (the output says so).
// 2. Pipeline: the real DeepTamSystem runs on the host with the host's best int8 path, with the
//    models and system options of `deeptam run` (cli/run_full.cc full_loop_options: one
//    definition). Every int8 path is bit-exact with the reference and so with the board's NEON
//    path (tests/kernels), so the poses are the board's, and as long as no frame is dropped the
//    trajectory is `deeptam run`'s, byte for byte.
// 3. Time, the board's pool: with --cores 1 tracking and mapping share the core (a mapped
//    keyframe delays the frames behind it). With N >= 2 cores, K of them track (--tracking-cores;
//    default: the fewest that track within the camera period, at most N - 1) and the other N - K
//    map keyframes: each side's time is projected on its own share of the cores and of the DRAM
//    bandwidth (host/perf_model/perf_model.h), tracking never waits for a keyframe, and a mapped
//    keyframe is ready when its mapping core finishes. The host runs the system synchronously
//    (each keyframe mapped within the frame that makes it, as `deeptam run` does), so its poses
//    stay `deeptam run`'s; the frames that the board would track before their keyframe's depth
//    is ready (against the previous keyframe) are counted and reported, not re-tracked.
// 4. Real time: frames arrive at --camera-hz (30); a frame that arrives while the tracking core
//    is still busy is dropped (the system never sees it). Each dropped frame's pose is the last
//    estimate (what an application would have), and the trajectory with those held poses is
//    evaluated against the ground truth (TUM ATE / RPE, host/eval/trajectory_eval).
//
// Without --model: the shipped default (deeptam-edge, int8; cli/model_dir.h). --model random
// builds random-weight int8 models at --model-width / --model-labels (calibrated on uniform
// random inputs): the timing and memory figures are that configuration's, the accuracy is that
// of random weights and is printed as it is.
//
// --json prints one JSON object (host/io/json_out.h; figures that are not finite are null).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/mapped_file.h"
#include "cli/model_dir.h"
#include "cli/run_common.h"
#include "cli/sequence_helpers.h"
#include "cli/status_exit.h"
#include "cli/stop_signal.h"
#include "cli/threads_option.h"
#include "deeptam/dispatch.h"
#include "deeptam/mapping/mapper.h"
#include "deeptam/model_stats.h"
#include "deeptam/system/deeptam_system.h"
#include "host/dataset/dataset_source.h"
#include "host/dataset/trajectory.h"
#include "host/eval/trajectory_eval.h"
#include "host/io/json_out.h"
#include "host/perf_model/perf_model.h"
#include "ports/capture/calibration.h"
#include "quant/calibrate.h"
#include "quant/deeptam_graphs.h"
#include "quant/quantize.h"

namespace deeptam {
namespace cli {
namespace {

constexpr const char* kTool = "deeptam simulate";
constexpr int kNets = 6;
const char* const kArch[kNets] = {"tracking1",  "tracking2",  "tracking3",
                                  "mapping_fb", "mapping_nb", "mapping_refine"};

struct SimulateOptions {
  std::string board, sequence, frames, model, isa, layout = "auto", intrinsics, out;
  int cores = 0;           // 0: all of the board's cores
  int tracking_cores = 0;  // 0: the fewest that track within the camera period (<= cores - 1)
  int threads = 0;         // --threads: host threads of the replay (0 = the cores available)
  double mem_mb = 0;       // 0: the board's budget
  double camera_hz = 30;
  double depth_factor = 0;
  bool json = false, quiet = false, sensor_depth_all = false;
  perf::EdgeConfig edge;  // --model random: the random models' configuration
};

Status sim_fail(const char* what, const std::string& msg) { return fail(kTool, what, msg); }

// The models (cli/run_common.h's slots) and the options of `deeptam run` that load them.
struct SimModels {
  LoadedModels loaded;
  RunOptions run;
  const ModelView* views = loaded.views;
  size_t weights_bytes = 0;
  std::string desc;  // the "model" of the output
};

// The board's side: the memory fit on its kernel set and the projected network times.
struct BoardFit {
  const perf::Board* board = nullptr;
  perf::Board track_board, map_board;  // the pool's two partitions (one board at --cores 1)
  int tracking_cores = 1, mapping_cores = 0;
  size_t arena_bytes = 0;
  bool board_kernels_here = false;  // this build has the board's kernels (NEON)
  double budget_mb = 0, need_mb = 0;
  bool fits = false;
  perf::NetProjection nets[kNets];  // on the tracking partition (levels), mapping (the rest)
  perf::TrackingProjection tracking;
  perf::KeyframeProjection nominal_kf;  // full FIFO, int8 cost volumes: when the run maps none
};

// The real-time replay on the host: the system and the figures so far.
struct Replay {
  explicit Replay(double camera_hz) : replay(camera_hz) {}
  system::DeepTamSystem sys;
  std::unique_ptr<uint8_t, AlignedFree> arena;
  bool initialised = false;
  perf::RealTimeReplay replay;
  double mapping_busy_until = 0;  // --cores >= 2: the mapping cores' timeline
  int64_t mappings = 0, mapping_overlaps = 0, failures = 0, lost = 0, tracked = 0;
  // --cores >= 2: frames the board tracks before their keyframe's depth is ready (in total,
  // and the most for one keyframe).
  int64_t frames_before_ready = 0, max_frames_before_ready = 0;
  double kf_ms_sum = 0, kf_ms_max = 0;
  std::string host_kernel;
  dataset::List<dataset::StampedPose> gt, est;
  bool have_estimate = false;
  geometry::Se3 last_pose;
  double host_s = 0;
  // Accuracy with the held poses of dropped frames.
  eval::EvalResult ev;
  bool have_eval = false;
  std::string eval_note;
};

// Random inputs for g's graph inputs: images in [-0.5, 0.5], cost volumes in [0, 1], inverse
// depths in (0, 2].
quant::CalibSample random_sample(const quant::Graph& g) {
  std::mt19937 rng(7);
  quant::CalibSample s;
  for (int32_t id : g.inputs) {
    const quant::GraphTensor& t = g.tensors[static_cast<size_t>(id)];
    const bool depth = t.name.find("depth") != std::string::npos || t.name == "d_prev";
    std::uniform_real_distribution<float> u(depth ? 0.05f : -0.5f, depth ? 2.0f : 1.0f);
    std::vector<float> v(static_cast<size_t>(t.elements()));
    for (float& x : v) x = u(rng);
    s.inputs[t.name] = std::move(v);
  }
  return s;
}

// A random-weight float graph of `arch` at e's configuration, calibrated on one sample of
// uniform random inputs and quantized to int8: the edge model's size and time, without its
// trained weights.
Status random_int8_model(const std::string& arch, const perf::EdgeConfig& e,
                         quant::ModelBlob* out) {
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
    return sim_fail(arch.c_str(), error);
  }
  if (ModelView::parse(fblob.data(), fblob.size(), &fm) != Status::kOk ||
      quant::graph_from_model(fm, &g, &error) != Status::kOk) {
    return sim_fail(arch.c_str(), "cannot read the random graph back: " + error);
  }
  quant::Calibration cal;
  quant::QuantizedModel qm;
  quant::DtqWriter qw;
  if (quant::calibrate(g, {random_sample(g)}, {}, &cal, &error) != Status::kOk ||
      quant::quantize_model(g, cal, {}, &qm, &error) != Status::kOk ||
      quant::graph_to_writer(qm.graph, &qw, &error) != Status::kOk ||
      out->assign(qw, &error) != Status::kOk) {
    return sim_fail(arch.c_str(), "random int8 model: " + error);
  }
  return Status::kOk;
}

// --model random: six random int8 models at o.edge; otherwise the folder (NAME: a shipped
// model, default deeptam-edge) loaded as `deeptam run` loads it.
Status load_models(const SimulateOptions& o, SimModels* m) {
  RunOptions& ro = m->run;
  ro.isa = o.isa;
  ro.threads = o.threads;
  ro.iterations = o.edge.iterations;
  ro.nb_iterations = o.edge.nb_iterations;
  ro.sensor_depth_all = o.sensor_depth_all;
  ro.quiet = o.quiet;
  if (o.model == "random") {
    for (int i = 0; i < kNets; ++i) {
      if (!o.quiet) std::fprintf(stderr, "%s: building random int8 %s...\n", kTool, kArch[i]);
      quant::ModelBlob& blob = m->loaded.blobs[i];
      DEEPTAM_RETURN_IF_ERROR(random_int8_model(kArch[i], o.edge, &blob));
      ErrorInfo err;
      if (ModelView::parse(blob.data(), blob.size(), &m->loaded.views[i], &err) != Status::kOk) {
        return sim_fail(kArch[i], err.message());
      }
      m->weights_bytes += blob.size();
    }
    char random[160];
    std::snprintf(random, sizeof random,
                  "random int8 weights (timing and memory only), width %.6g, %d labels",
                  o.edge.width, static_cast<int>(o.edge.labels));
    m->desc = random;
    return Status::kOk;
  }
  std::string error;
  if (!resolve_model_dir(o.model.empty() ? kDefaultModelName : o.model, "int8", &ro.model,
                         &error)) {
    return sim_fail("model", error);
  }
  ro.tracking_levels = tracking_levels_in(ro.model);
  if (ro.tracking_levels == 0) return sim_fail("model", ro.model + " has no tracking1.dtq");
  ro.fixed_band_only = fixed_band_only_in(ro.model);
  if (ro.fixed_band_only) ro.nb_iterations = 0;  // as deeptam run: no narrow-band networks
  DEEPTAM_RETURN_IF_ERROR(load_full_loop_models(ro, &m->loaded));
  for (int i = 0; i < kNets; ++i) m->weights_bytes += m->loaded.files[i].size();
  m->desc = ro.model;
  return Status::kOk;
}

// The tracking levels of the loaded models on board `b`.
Status project_tracking_on(const perf::Board& b, const SimModels& m,
                           const system::SystemOptions& sopt, perf::NetProjection levels[3],
                           perf::TrackingProjection* out) {
  std::string error;
  for (int i = 0; i < sopt.tracker.levels; ++i) {
    if (perf::project_model(kArch[i], m.views[i], /*as_int8=*/false, b, &levels[i], &error) !=
        Status::kOk) {
      return sim_fail(kArch[i], error);
    }
  }
  *out = perf::project_tracking(levels, b, sopt.tracker.width, sopt.tracker.height,
                                sopt.tracker.iterations, sopt.tracker.levels);
  return Status::kOk;
}

// The tracking cores of the pool: --tracking-cores, else the fewest whose projected tracking
// frame fits the camera period (all but one core at most: mapping keeps one).
Status tracking_cores_of(const SimulateOptions& o, const SimModels& m,
                         const system::SystemOptions& sopt, BoardFit* f) {
  f->tracking_cores = 1;
  if (o.cores <= 1) return Status::kOk;
  if (o.tracking_cores > 0) {
    if (o.tracking_cores >= o.cores) {
      return sim_fail("--tracking-cores", "must leave at least one of the --cores for mapping");
    }
    f->tracking_cores = o.tracking_cores;
    return Status::kOk;
  }
  for (int k = 1; k < o.cores; ++k) {
    f->tracking_cores = k;
    perf::NetProjection levels[3];
    perf::TrackingProjection t;
    DEEPTAM_RETURN_IF_ERROR(
        project_tracking_on(perf::partition(*f->board, k, o.cores), m, sopt, levels, &t));
    if (t.ms <= 1000.0 / o.camera_hz) break;
  }
  return Status::kOk;
}

// The memory fit on the board's kernel set and the projected times of the loaded models on
// the pool's partitions.
Status fit_board(const SimulateOptions& o, const SimModels& m, const system::SystemOptions& sopt,
                 BoardFit* f) {
  const perf::Board& board = *f->board;
  const KernelTable& kernels = default_kernels();
  IsaSet board_isa = IsaSet::of(Isa::kReference).with(Isa::kNeon);
  if (board.loops.isa == Isa::kNeonDot) board_isa = board_isa.with(Isa::kNeonDot);
  ErrorInfo err;
  if (system::DeepTamSystem::required_arena_bytes(m.views, m.views + 3, kernels, board_isa, sopt,
                                                  &f->arena_bytes, &err) != Status::kOk) {
    return sim_fail("model", err.message());
  }
  f->board_kernels_here = (kernels.compiled.bits() & board_isa.bits()) == board_isa.bits();
  f->budget_mb = o.mem_mb > 0 ? o.mem_mb : static_cast<double>(board.budget_mb);
  f->need_mb = static_cast<double>(m.weights_bytes + f->arena_bytes) / (1024.0 * 1024.0);
  f->fits = f->need_mb <= f->budget_mb;
  DEEPTAM_RETURN_IF_ERROR(tracking_cores_of(o, m, sopt, f));
  f->mapping_cores = o.cores - f->tracking_cores;
  f->track_board = perf::partition(board, f->tracking_cores, o.cores);
  f->map_board =
      f->mapping_cores > 0 ? perf::partition(board, f->mapping_cores, o.cores) : f->track_board;
  DEEPTAM_RETURN_IF_ERROR(project_tracking_on(f->track_board, m, sopt, f->nets, &f->tracking));
  std::string error;
  for (int i = 3; i < kNets; ++i) {
    if (m.views[i].num_ops() == 0) continue;  // a fixed-band-only folder has no NB / refine
    if (perf::project_model(kArch[i], m.views[i], /*as_int8=*/false, f->map_board, &f->nets[i],
                            &error) != Status::kOk) {
      return sim_fail(kArch[i], error);
    }
  }
  const mapping::CostVolumeConfig& cvc = sopt.mapper.cost_volume;
  const int32_t nb = sopt.mapper.fixed_band_only ? 0 : sopt.nb_iterations;
  f->nominal_kf =
      perf::project_keyframe(f->nets[3], f->nets[4], f->nets[5], f->map_board, nb, 1 + 2 * nb,
                             cvc.labels, cvc.cv_width(), cvc.cv_height(), cvc.frames);
  return Status::kOk;
}

void print_fit(const BoardFit& f, const SimModels& m) {
  std::fprintf(stderr,
               "%s: %s: weights %.1f MiB + arena %.1f MiB = %.1f MiB of a %.0f MiB budget: %s\n",
               kTool, f.board->name, static_cast<double>(m.weights_bytes) / 1048576.0,
               static_cast<double>(f.arena_bytes) / 1048576.0, f.need_mb, f.budget_mb,
               f.fits ? "fits" : "DOES NOT FIT");
}

// The models and arena do not fit --mem: said on stderr (and --json), the sequence not run.
Status report_no_fit(const SimulateOptions& o, const BoardFit& f, const SimModels& m) {
  print_fit(f, m);
  std::fprintf(stderr,
               "%s: the models and arena need %.1f MiB but --mem allows %.0f MiB; not "
               "running the sequence\n",
               kTool, f.need_mb, f.budget_mb);
  if (o.json) {
    io::Json js;
    js["board"] = f.board->name;
    js["fits_memory"] = false;
    js["weights_bytes"] = m.weights_bytes;
    js["arena_bytes"] = f.arena_bytes;
    js["mem_budget_mb"] = f.budget_mb;
    js["projected_tracking_fps"] = nullptr;
    js["projected_keyframe_ms"] = f.nominal_kf.ms;
    js["dropped_frames"] = 0;
    js["frames"] = 0;
    std::printf("%s\n", io::json_line(js).c_str());
  }
  return Status::kUnsupported;
}

// The system over its host arena, at the first processed frame (its ground truth, if any, is
// the initial pose); host_kernel: the conv kernel the host runs.
Status init_system(const capture::Frame& frame, const SimModels& m, system::SystemOptions* sopt,
                   Replay* r) {
  if (frame.has_pose) {
    sopt->init_pose.R = frame.T_w2c.linear();
    sopt->init_pose.t = frame.T_w2c.translation();
  }
  const KernelTable& kernels = default_kernels();
  size_t host_arena = 0;
  ErrorInfo err;
  if (system::DeepTamSystem::required_arena_bytes(m.views, m.views + 3, kernels, kernels.runnable,
                                                  *sopt, &host_arena, &err) != Status::kOk) {
    return sim_fail("model", err.message());
  }
  r->arena = aligned_array<uint8_t>(host_arena);
  if (r->sys.init(m.views, m.views + 3, kernels, ByteSpan{r->arena.get(), host_arena}, *sopt) !=
      Status::kOk) {
    return sim_fail("system", r->sys.last_error().message());
  }
  const Engine* e = r->sys.tracker().engine(1);
  for (int32_t op = 0; e != nullptr && op < e->num_ops(); ++op) {
    if (std::strstr(e->kernel_name(op), "conv2d_s8") != nullptr) {
      r->host_kernel = e->kernel_name(op);
      break;
    }
  }
  r->initialised = true;
  return Status::kOk;
}

// Frame n, which found the board idle: through the system, and its projected board time:
// tracking (again for each re-tracking attempt after a failure), plus the keyframe mapping when
// it ran now (on its own core with --cores >= 2).
Status process_frame(const SimulateOptions& o, const BoardFit& f, const SimModels& m, int64_t n,
                     const capture::Frame& frame, CanonicalFrames* canon,
                     system::SystemOptions* sopt, Replay* r) {
  if (!r->initialised) DEEPTAM_RETURN_IF_ERROR(init_system(frame, m, sopt, r));
  const float* sensor = nullptr;
  DEEPTAM_RETURN_IF_ERROR(canon->resample(frame, true, &sensor));
  system::SystemFrameResult fr;
  if (r->sys.feed_frame(canon->rgb.data(), sensor, &fr) != Status::kOk) {
    return sim_fail("system", r->sys.last_error().message());
  }
  double ms = fr.tracked ? f.tracking.ms : 0.0;
  if (fr.tracking_failed) ms += f.tracking.ms;
  r->tracked += fr.tracked ? 1 : 0;
  r->failures += fr.tracking_failed ? 1 : 0;
  r->lost += fr.lost ? 1 : 0;
  if (fr.keyframe_mapped) {
    const mapping::MapperStats& st = r->sys.mapper().stats();
    const mapping::CostVolumeConfig& cvc = sopt->mapper.cost_volume;
    const perf::KeyframeProjection kf = perf::project_keyframe(
        f.nets[3], f.nets[4], f.nets[5], f.map_board, st.nb_iterations, st.cost_volume_calls,
        cvc.labels, cvc.cv_width(), cvc.cv_height(), st.frames_used);
    ++r->mappings;
    r->kf_ms_sum += kf.ms;
    r->kf_ms_max = std::max(r->kf_ms_max, kf.ms);
    if (f.mapping_cores > 0) {
      // The keyframe is handed to the mapping cores once this frame is tracked; frames that
      // arrive before its depth is ready are tracked against the previous keyframe on the board.
      const double period = 1000.0 / o.camera_hz;
      const double handed = static_cast<double>(n) * period + ms;
      if (handed < r->mapping_busy_until) ++r->mapping_overlaps;  // waits for the mapping cores
      r->mapping_busy_until = std::max(handed, r->mapping_busy_until) + kf.ms;
      const auto before = static_cast<int64_t>(
          std::ceil((r->mapping_busy_until - static_cast<double>(n) * period) / period) - 1);
      r->frames_before_ready += std::max<int64_t>(0, before);
      r->max_frames_before_ready = std::max(r->max_frames_before_ready, before);
    } else {
      ms += kf.ms;
    }
  }
  r->replay.processed(ms);
  r->last_pose = fr.world_to_camera;
  r->have_estimate = true;
  r->est.push_back(stamped_pose(frame.timestamp, r->last_pose));
  if (!o.quiet) {
    std::fprintf(stderr, "\rframe %lld  processed %lld  dropped %lld  keyframes %d  mapped %lld   ",
                 static_cast<long long>(n + 1),
                 static_cast<long long>(r->replay.processed_frames()),
                 static_cast<long long>(r->replay.dropped()), fr.keyframes,
                 static_cast<long long>(r->mappings));
  }
  return Status::kOk;
}

// The sequence in real time: frames arrive at --camera-hz; one that arrives while the board is
// busy is dropped and holds the last pose. Ends at the end of the range or at a stop signal.
Status replay_sequence(const SimulateOptions& o, const BoardFit& f, const SimModels& m,
                       system::SystemOptions* sopt, Replay* r) {
  dataset::DatasetOptions dopt;
  DEEPTAM_RETURN_IF_ERROR(
      dataset_options(kTool, o.frames, o.layout, o.intrinsics, o.depth_factor, &dopt));
  dataset::DatasetSource src;
  if (src.open(o.sequence, dopt) != Status::kOk) return sim_fail("sequence", src.last_error());
  const capture::SourceInfo& info = src.info();
  CanonicalFrames canon;
  canon.tool = kTool;
  DEEPTAM_RETURN_IF_ERROR(canon.init(capture::camera_calibration(info.calibration),
                                     sopt->tracker.intrinsics, sopt->tracker.width,
                                     sopt->tracker.height));
  auto src_rgb = aligned_array<uint8_t>(info.rgb_bytes());
  auto src_depth = aligned_array<float>(info.depth_elements());
  capture::Frame frame;
  bind_frame_buffers(info, src_rgb.get(), src_depth.get(), &frame);
  const SteadyClock::time_point t_start = SteadyClock::now();
  install_stop_handler();  // SIGINT / SIGTERM: the figures of the frames simulated so far
  for (int64_t n = 0;; ++n) {
    if (stop_signal() != 0) break;
    if (src.next(&frame) != Status::kOk) return sim_fail("sequence", src.last_error());
    if (frame.end_of_stream) break;
    if (frame.has_pose) {
      geometry::Se3 T;
      T.R = frame.T_w2c.linear();
      T.t = frame.T_w2c.translation();
      r->gt.push_back(stamped_pose(frame.timestamp, T));
    }
    if (!r->replay.arrives(n)) {
      // Dropped: the application still reports its last pose for this frame.
      if (r->have_estimate) r->est.push_back(stamped_pose(frame.timestamp, r->last_pose));
      continue;
    }
    DEEPTAM_RETURN_IF_ERROR(process_frame(o, f, m, n, frame, &canon, sopt, r));
  }
  if (!o.quiet) std::fprintf(stderr, "\n");
  r->host_s = ms_since(t_start) / 1000.0;
  return Status::kOk;
}

// TUM ATE / RPE of the replayed trajectory (dropped frames hold the last pose); --trajectory.
Status evaluate(const SimulateOptions& o, Replay* r) {
  if (r->gt.size() >= 2 && r->est.size() >= 2) {
    r->have_eval = eval::evaluate_trajectory(r->gt, r->est, eval::EvalOptions(), &r->ev,
                                             &r->eval_note) == Status::kOk;
  } else {
    r->eval_note = "the sequence has no ground truth";
  }
  std::string error;
  if (!o.out.empty() &&
      dataset::write_tum_trajectory(o.out, r->est.data(), r->est.size(), &error) != Status::kOk) {
    return sim_fail("--trajectory", error);
  }
  return Status::kOk;
}

double keyframe_ms(const BoardFit& f, const Replay& r) {
  return r.mappings > 0 ? r.kf_ms_sum / static_cast<double>(r.mappings) : f.nominal_kf.ms;
}

io::Json simulate_json(const SimulateOptions& o, const BoardFit& f, const SimModels& m,
                       const Replay& r) {
  io::Json js;
  js["board"] = f.board->name;
  js["example"] = f.board->example;
  js["cores"] = o.cores;
  js["tracking_cores"] = f.tracking_cores;
  js["mapping_cores"] = f.mapping_cores;
  js["board_path"] = isa_name(f.board->loops.isa);
  js["host_kernel"] = r.host_kernel;
  js["model"] = m.desc;
  js["fits_memory"] = f.fits;
  js["weights_bytes"] = m.weights_bytes;
  js["arena_bytes"] = f.arena_bytes;
  js["mem_budget_mb"] = f.budget_mb;
  js["projected_tracking_ms"] = f.tracking.ms;
  js["projected_tracking_fps"] = r.replay.fps();
  js["projected_keyframe_ms"] = keyframe_ms(f, r);
  js["projected_keyframe_ms_max"] = r.mappings > 0 ? r.kf_ms_max : f.nominal_kf.ms;
  js["keyframes"] = r.sys.keyframes();
  js["keyframes_mapped"] = r.mappings;
  js["mapping_overlaps"] = r.mapping_overlaps;
  js["frames_before_keyframe_ready"] = r.frames_before_ready;
  js["frames_before_keyframe_ready_max"] = r.max_frames_before_ready;
  js["latency_ms_mean"] = r.replay.mean_latency_ms();
  js["latency_ms_max"] = r.replay.max_latency_ms();
  js["frames"] = r.replay.frames();
  js["processed_frames"] = r.replay.processed_frames();
  js["dropped_frames"] = r.replay.dropped();
  js["tracking_failures"] = r.failures;
  js["lost"] = r.lost;
  if (r.have_eval) {
    const eval::EvalResult& ev = r.ev;
    js["ate_rmse_m"] = ev.ate.error.rmse;
    // RPE over 1 s needs a sequence longer than 1 s (null: no pair).
    const bool rpe = ev.rpe_second.trans.count > 0;
    js["rpe_1s_trans_rmse_m"] = rpe ? io::Json(ev.rpe_second.trans.rmse) : io::Json(nullptr);
    js["rpe_1s_rot_rmse_deg"] = rpe ? io::Json(ev.rpe_second.rot_deg.rmse) : io::Json(nullptr);
    js["drift_m_per_s"] = rpe ? io::Json(ev.drift_m_per_s) : io::Json(nullptr);
    js["rpe_1frame_trans_rmse_m"] = ev.rpe_frame.trans.rmse;
  } else {
    js["accuracy"] = nullptr;
    js["accuracy_note"] = r.eval_note;
  }
  js["host_seconds"] = r.host_s;
  js["status"] = stop_signal() ? "interrupted" : "complete";
  return js;
}

void print_report(const SimulateOptions& o, const BoardFit& f, const SimModels& m,
                  const Replay& r) {
  print_fit(f, m);
  if (!f.board_kernels_here) {
    std::printf(
        "note: this build has no NEON kernels; the arena counts their workspaces as the "
        "reference kernels'\n");
  }
  std::printf("board %s (%s), %d core(s), board path %s; host ran %s (bit-exact with it)\n",
              f.board->name, f.board->example, o.cores, isa_name(f.board->loops.isa),
              r.host_kernel.c_str());
  std::printf("model: %s\n", m.desc.c_str());
  std::printf("memory: weights %zu B + arena %zu B = %.1f MiB of %.0f MiB: %s\n", m.weights_bytes,
              f.arena_bytes, f.need_mb, f.budget_mb, f.fits ? "fits" : "DOES NOT FIT");
  std::printf(
      "projected: tracking frame %.1f ms (%.1f fps max), keyframe mapped %.0f ms "
      "(mean of the %lld mapped of %d keyframes; nominal %.0f ms)\n",
      f.tracking.ms, f.tracking.ms > 0 ? 1000.0 / f.tracking.ms : 0.0, keyframe_ms(f, r),
      static_cast<long long>(r.mappings), r.sys.keyframes(), f.nominal_kf.ms);
  const std::string cores =
      f.mapping_cores > 0
          ? "; tracking on " + std::to_string(f.tracking_cores) + " core(s), mapping on " +
                std::to_string(f.mapping_cores) + " (" + std::to_string(r.mapping_overlaps) +
                " mappings waited for them; " + std::to_string(r.frames_before_ready) +
                " frames tracked before their keyframe was ready, at most " +
                std::to_string(r.max_frames_before_ready) + " for one)"
          : "";
  std::printf(
      "real time at %.0f Hz: %lld frames, %lld processed, %lld dropped; %.1f fps; "
      "latency mean %.1f ms, max %.1f ms%s\n",
      o.camera_hz, static_cast<long long>(r.replay.frames()),
      static_cast<long long>(r.replay.processed_frames()),
      static_cast<long long>(r.replay.dropped()), r.replay.fps(), r.replay.mean_latency_ms(),
      r.replay.max_latency_ms(), cores.c_str());
  if (r.have_eval) {
    const eval::EvalResult& ev = r.ev;
    std::printf(
        "accuracy (TUM, dropped frames hold the last pose): ATE RMSE %.3f m, RPE 1 s "
        "%.3f m / %.2f deg RMSE (%zu pairs), drift %.3f m/s, RPE 1 frame %.4f m; %lld "
        "tracking failures, %lld lost\n",
        ev.ate.error.rmse, ev.rpe_second.trans.rmse, ev.rpe_second.rot_deg.rmse,
        ev.rpe_second.trans.count, ev.drift_m_per_s, ev.rpe_frame.trans.rmse,
        static_cast<long long>(r.failures), static_cast<long long>(r.lost));
  } else {
    std::printf("accuracy: not evaluated (%s)\n", r.eval_note.c_str());
  }
  std::printf("host time %.1f s\n", r.host_s);
}

Status simulate(const SimulateOptions& options) {
  BoardFit f;
  f.board = perf::find_board(options.board);
  if (f.board == nullptr) {
    return sim_fail("--board",
                    "unknown board '" + options.board + "' (" + perf::board_names() + ")");
  }
  SimulateOptions o = options;
  if (o.cores == 0) o.cores = f.board->cores;
  if (o.cores < 1 || o.cores > f.board->cores) {
    return sim_fail("--cores",
                    "must be 1.." + std::to_string(f.board->cores) + " on " + f.board->name);
  }
  if (!(o.camera_hz > 0)) return sim_fail("--camera-hz", "must be > 0");
  std::unique_ptr<SimModels> m(new SimModels);
  DEEPTAM_RETURN_IF_ERROR(load_models(o, m.get()));
  system::SystemOptions sopt;
  DEEPTAM_RETURN_IF_ERROR(full_loop_options(m->run, m->loaded, &sopt));
  DEEPTAM_RETURN_IF_ERROR(fit_board(o, *m, sopt, &f));
  if (!f.fits) return report_no_fit(o, f, *m);
  std::unique_ptr<Replay> r(new Replay(o.camera_hz));
  DEEPTAM_RETURN_IF_ERROR(replay_sequence(o, f, *m, &sopt, r.get()));
  if (r->replay.frames() == 0) return sim_fail("sequence", "no frames in the range");
  DEEPTAM_RETURN_IF_ERROR(evaluate(o, r.get()));
  if (o.json) {
    std::printf("%s\n", io::json_line(simulate_json(o, f, *m, *r)).c_str());
  } else {
    print_report(o, f, *m, *r);
  }
  return report_stop(kTool, "after " + std::to_string(r->replay.frames()) +
                                " frames; the figures cover those frames");
}

}  // namespace

void add_simulate_command(CLI::App& app) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Host simulation of a Cortex-A board: memory fit, projected time, real-time "
      "replay with drops, accuracy");
  cmd->add_option("--board", o->board, perf::board_names())->required();
  cmd->add_option("--cores", o->cores,
                  "Cores of the board (default: all of them): with 2 or more, tracking and "
                  "mapping run side by side");
  cmd->add_option("--tracking-cores", o->tracking_cores,
                  "With --cores >= 2: cores that track, the others map (default: the fewest that "
                  "track within the camera period)");
  cmd->add_option("--mem", o->mem_mb, "Memory budget in MiB (default: the board's)");
  cmd->add_option("--sequence", o->sequence, "Sequence folder (TUM RGB-D or 7-Scenes)")->required();
  cmd->add_option("--frames", o->frames, "Inclusive 0-based range A:B in rgb.txt order");
  cmd->add_option("--model", o->model,
                  "Shipped model NAME or folder of int8 .dtq models, as deeptam run (default: "
                  "deeptam-edge), or 'random': random int8 models at --model-width / "
                  "--model-labels");
  cmd->add_option("--model-width", o->edge.width, "--model random: width multiplier")
      ->capture_default_str();
  cmd->add_option("--model-labels", o->edge.labels, "--model random: depth labels")
      ->capture_default_str();
  cmd->add_option("--nb-iterations", o->edge.nb_iterations,
                  "Narrow-band iterations per mapping (0 with a fixed-band-only model)")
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
    const int rc = exit_code(simulate(*o));  // 0, 1 (error) or 128 + signal
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace cli
}  // namespace deeptam
