// deeptam bench --project BOARD [--json] [--project-model NAME|DIR] [--project-width W]
//                          [--project-labels L] [--project-iterations N] [--project-nb-iterations
//                          N]
// Projected single-core time of the edge default model (host/perf_model/perf_model.h EdgeConfig) on
// cortex-a76 | cortex-a72 | cortex-a55: tracking frame (the levels the model has) ms and fps, one
// mapped keyframe (fixed band + N x (narrow band + refinement) + the cost volumes), per network.
// The graphs are quant/'s builders with zero weights (only the shapes matter), priced as their int8
// models; the performance model is the one `deeptam simulate` uses.
#include "cli/bench_project.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "cli/mapped_file.h"
#include "cli/model_dir.h"
#include "deeptam/isa.h"
#include "deeptam/model.h"
#include "host/io/json_out.h"
#include "quant/deeptam_graphs.h"

namespace deeptam {
namespace cli {
namespace {

// Metadata `key` of the .dtq at `path` into *value ("" when absent). False with *error set when
// the file cannot be mapped or parsed.
bool read_model_meta(const std::string& path, const char* key, std::string* value,
                     std::string* error) {
  MappedFile file;
  if (file.open(path, error) != Status::kOk) return false;
  ModelView view;
  ErrorInfo err;
  if (ModelView::parse(file.data(), file.size(), &view, &err) != Status::kOk) {
    *error = path + ": " + err.message();
    return false;
  }
  const char* v = view.meta(key);
  *value = v != nullptr ? v : "";
  return true;
}

// Projected figures: four significant digits.
io::Json four_digits(double v) { return io::json_number(v, "%.4g"); }

struct NetSums {
  int64_t tile_macs = 0;
  double compute = 0, memory = 0;
  int memory_bound = 0;
};

NetSums sums(const perf::NetProjection& n) {
  NetSums s;
  for (const perf::OpProjection& op : n.ops) {
    s.tile_macs += op.tile_macs;
    s.compute += op.compute_ms;
    s.memory += op.memory_ms;
    s.memory_bound += op.memory_ms > op.compute_ms ? 1 : 0;
  }
  return s;
}

io::Json net_json(const perf::NetProjection& n, int runs) {
  const NetSums s = sums(n);
  return {{"net", n.name},
          {"runs", runs},
          {"macs", n.macs},
          {"tile_macs", s.tile_macs},
          {"ms", four_digits(n.ms)},
          {"compute_ms", four_digits(s.compute)},
          {"memory_ms", four_digits(s.memory)},
          {"ops", n.ops.size()},
          {"memory_bound_ops", s.memory_bound}};
}

void net_row(const perf::NetProjection& n, int runs) {
  const NetSums s = sums(n);
  std::printf("| %s | %d | %.1f | %.1f | %.2f | %.2f | %.2f |\n", n.name.c_str(), runs,
              static_cast<double>(n.macs) * 1e-6, static_cast<double>(s.tile_macs) * 1e-6,
              s.compute, s.memory, n.ms);
}

}  // namespace

Status project_edge_network(const std::string& arch, const perf::EdgeConfig& e,
                            const perf::Board& board, const char* tool, perf::NetProjection* out) {
  quant::NetConfig cfg;
  cfg.arch = arch;
  cfg.width = e.width;
  cfg.labels = e.labels;
  if (arch.rfind("mapping", 0) == 0) {
    cfg.width_px = e.width_px;
    cfg.height_px = e.height_px;
  }
  quant::DtqWriter w;
  quant::ModelBlob blob;
  std::string error;
  ModelView view;
  ErrorInfo err;
  Status s = quant::build_network(cfg, quant::zero_weights(), &w, &error);
  if (s == Status::kOk) s = blob.assign(w, &error);
  if (s == Status::kOk && ModelView::parse(blob.data(), blob.size(), &view, &err) != Status::kOk) {
    s = err.status();
    error = err.message();
  }
  if (s == Status::kOk) s = perf::project_model(arch, view, /*as_int8=*/true, board, out, &error);
  if (s != Status::kOk) std::fprintf(stderr, "%s: %s: %s\n", tool, arch.c_str(), error.c_str());
  return s;
}

void add_bench_project_options(CLI::App* cmd, ProjectBenchOptions* o) {
  cmd->add_option("--project", o->board,
                  "projected time of --project-model (default deeptam-edge) on a board (" +
                      perf::board_names() + "), on --threads cores of it (default 1)");
  o->width_option = cmd->add_option("--project-width", o->edge.width,
                                    "--project: network width multiplier (default: the "
                                    "--project-model's, else 0.5)");
  o->labels_option = cmd->add_option("--project-labels", o->edge.labels,
                                     "--project: depth labels of the mapping (default: the "
                                     "--project-model's, else 32)");
  cmd->add_option("--project-model", o->model,
                  "--project: shipped model NAME or folder whose pipeline is projected: its "
                  "tracking levels and, without mapping_nb.dtq, no narrow band (empty: the full "
                  "three-level pipeline)")
      ->capture_default_str();
  cmd->add_option("--project-iterations", o->edge.iterations,
                  "--project: tracking passes per frame")
      ->capture_default_str();
  o->nb_iterations_option =
      cmd->add_option("--project-nb-iterations", o->edge.nb_iterations,
                      "--project: narrow-band iterations per keyframe (default: the model's, "
                      "else 3)");
  cmd->add_flag("--project-ops", o->ops, "--project: every op of the projected networks");
  std::string classes;
  for (const std::string& c : perf::kernel_classes()) classes += (classes.empty() ? "" : ", ") + c;
  cmd->add_option("--project-kernel", o->kernels,
                  "--project: CLASS=FACTOR, the compute of that kernel class FACTOR x faster "
                  "than the loop table (a new kernel's measured speed-up); classes: " +
                      classes);
}

namespace {

// --project-model: the model's tracking levels, width, labels and narrow band (none without
// mapping_nb.dtq) into *e, and the line that describes it into *desc.
Status apply_project_model(const ProjectBenchOptions& o, const char* tool, perf::EdgeConfig* e,
                           std::string* desc) {
  *desc = "the full pipeline";
  if (o.model.empty()) return Status::kOk;
  std::string dir, error;
  if (!resolve_model_dir(o.model, "int8", &dir, &error)) {
    std::fprintf(stderr, "%s: --project-model: %s\n", tool, error.c_str());
    return Status::kInvalidArgument;
  }
  e->tracking_levels = tracking_levels_in(dir);
  if (e->tracking_levels == 0) {
    std::fprintf(stderr, "%s: --project-model: %s has no tracking1.dtq\n", tool, dir.c_str());
    return Status::kInvalidArgument;
  }
  // The projected graphs take the model's width and labels; a different explicit value is a
  // contradiction, not an override->
  const auto take = [&](const char* file, const char* key, const char* flag,
                        const CLI::Option* option, double* value) {
    std::string text;
    if (!is_file(dir + "/" + file)) return true;
    if (!read_model_meta(dir + "/" + file, key, &text, &error)) return false;
    if (text.empty()) return true;
    const double v = std::atof(text.c_str());
    if (option != nullptr && option->count() > 0 && *value != v) {
      char given[32];
      std::snprintf(given, sizeof given, "%.4g", *value);
      error = std::string(flag) + " " + given + " contradicts " + file + "'s " + key + " = " + text;
      return false;
    }
    *value = v;
    return true;
  };
  double labels = e->labels;
  if (!take("tracking1.dtq", "width", "--project-width", o.width_option, &e->width) ||
      !take("mapping_fb.dtq", "labels", "--project-labels", o.labels_option, &labels)) {
    std::fprintf(stderr, "%s: --project-model %s: %s\n", tool, o.model.c_str(), error.c_str());
    return Status::kInvalidArgument;
  }
  e->labels = static_cast<int>(labels);
  const bool given_nb = o.nb_iterations_option != nullptr && o.nb_iterations_option->count() > 0;
  if (!given_nb && fixed_band_only_in(dir)) e->nb_iterations = 0;
  *desc = dir + " (" + std::to_string(e->tracking_levels) + " tracking level" +
          (e->tracking_levels == 1 ? "" : "s") +
          (fixed_band_only_in(dir) ? ", fixed band only)" : ")");
  return Status::kOk;
}

}  // namespace

Status resolve_project(const ProjectBenchOptions& o, perf::Board* board, perf::EdgeConfig* edge,
                       std::string* model_desc) {
  const char* tool = "deeptam bench";
  const perf::Board* known = perf::find_board(o.board);
  if (known == nullptr) {
    std::fprintf(stderr, "%s: unknown board '%s' (%s)\n", tool, o.board.c_str(),
                 perf::board_names().c_str());
    return Status::kInvalidArgument;
  }
  perf::Board& threaded = *board;
  threaded = *known;
  threaded.threads = o.threads > 0 ? o.threads : known->cores;  // --threads 0: every core
  if (threaded.threads > known->cores) {
    std::fprintf(stderr, "%s: --threads %d: %s has %d cores\n", tool, threaded.threads, known->name,
                 known->cores);
    return Status::kInvalidArgument;
  }
  for (const std::string& k : o.kernels) {
    const size_t eq = k.find('=');
    const std::string cls = k.substr(0, eq);
    const double factor = eq == std::string::npos ? 0.0 : std::atof(k.c_str() + eq + 1);
    const auto& known_classes = perf::kernel_classes();
    if (std::find(known_classes.begin(), known_classes.end(), cls) == known_classes.end() ||
        !(factor > 0)) {
      std::fprintf(stderr,
                   "%s: --project-kernel %s: not CLASS=FACTOR with a known class and a "
                   "factor > 0\n",
                   tool, k.c_str());
      return Status::kInvalidArgument;
    }
    threaded.speedups.push_back({cls, factor});
  }
  *edge = o.edge;
  return apply_project_model(o, tool, edge, model_desc);
}

namespace {

// The projected networks and the frame / keyframe figures of one projection.
struct Projection {
  perf::NetProjection levels[3], fb, nb, refine;
  perf::TrackingProjection tr;
  perf::KeyframeProjection kf;
  double fps = 0;
};

Status project_all(const perf::Board& board, const perf::EdgeConfig& e, Projection* p) {
  const char* tool = "deeptam bench";
  for (int l = 0; l < 3; ++l) {
    DEEPTAM_RETURN_IF_ERROR(
        project_edge_network("tracking" + std::to_string(l + 1), e, board, tool, &p->levels[l]));
  }
  DEEPTAM_RETURN_IF_ERROR(project_edge_network("mapping_fb", e, board, tool, &p->fb));
  DEEPTAM_RETURN_IF_ERROR(project_edge_network("mapping_nb", e, board, tool, &p->nb));
  DEEPTAM_RETURN_IF_ERROR(project_edge_network("mapping_refine", e, board, tool, &p->refine));
  p->tr = perf::project_tracking(p->levels, board, e.width_px, e.height_px, e.iterations,
                                 e.tracking_levels);
  p->kf = perf::project_keyframe(p->fb, p->nb, p->refine, board, e.nb_iterations, e.cost_volumes(),
                                 e.labels, e.width_px, e.height_px, e.frames);
  p->fps = p->tr.ms > 0 ? 1000.0 / p->tr.ms : 0;
  return Status::kOk;
}

// How much faster the networks alone, the tracking inputs alone, or both would have to be for
// a tracking frame of `target_ms` (0: not reachable that way).
struct Needed {
  double networks = 0, inputs = 0, both = 0;
};

Needed needed_for(const perf::TrackingProjection& tr, double target_ms) {
  const double inputs = tr.iterations * tr.input_ms, nets = tr.ms - inputs;
  Needed n;
  n.both = tr.ms / target_ms;
  n.networks = inputs < target_ms ? nets / (target_ms - inputs) : 0;
  n.inputs = nets < target_ms ? inputs / (target_ms - nets) : 0;
  return n;
}

io::Json needed_json(const perf::TrackingProjection& tr, double fps) {
  const Needed n = needed_for(tr, 1000.0 / fps);
  const auto factor = [](double v) { return v > 0 ? four_digits(std::max(1.0, v)) : nullptr; };
  return {{"fps", fps},
          {"networks_x", factor(n.networks)},
          {"inputs_x", factor(n.inputs)},
          {"both_x", four_digits(std::max(1.0, n.both))}};
}

io::Json ops_json(const perf::NetProjection& n) {
  io::Json ops = io::Json::array();
  for (const perf::OpProjection& op : n.ops) {
    const perf::LayerShape& l = op.shape;
    ops.push_back({{"name", l.name},
                   {"op", op_type_name(l.op)},
                   {"class", op.kernel_class},
                   {"in", {l.h, l.w, l.cin}},
                   {"out", {l.ho, l.wo, l.cout}},
                   {"kernel", {l.kh, l.kw}},
                   {"stride", {l.sh, l.sw}},
                   {"macs", op.macs},
                   {"tile_macs", op.tile_macs},
                   {"compute_ms", four_digits(op.compute_ms)},
                   {"memory_ms", four_digits(op.memory_ms)},
                   {"ms", four_digits(op.ms)}});
  }
  return ops;
}

void print_json(const perf::Board& board, const perf::EdgeConfig& e, const std::string& model_desc,
                const Projection& p, bool ops) {
  const auto runs = [&](int l) { return l < e.tracking_levels ? e.iterations : 0; };
  const auto net = [&](const perf::NetProjection& n, int r) {
    io::Json j = net_json(n, r);
    if (ops) j["ops"] = ops_json(n);
    return j;
  };
  io::Json model = {{"source", model_desc},
                    {"width", four_digits(e.width)},
                    {"labels", e.labels},
                    {"cost_volume", std::to_string(e.width_px) + "x" + std::to_string(e.height_px)},
                    {"frames", e.frames},
                    {"tracking_levels", e.tracking_levels},
                    {"iterations", e.iterations},
                    {"nb_iterations", e.nb_iterations}};
  io::Json tracking = {
      {"ms", four_digits(p.tr.ms)},
      {"fps", four_digits(p.fps)},
      {"input_ms", four_digits(p.tr.input_ms)},
      {"inputs_ms", four_digits(p.tr.iterations * p.tr.input_ms)},
      {"nets", {net(p.levels[0], runs(0)), net(p.levels[1], runs(1)), net(p.levels[2], runs(2))}},
      {"needed", {needed_json(p.tr, 30), needed_json(p.tr, 60)}}};
  io::Json keyframe = {
      {"ms", four_digits(p.kf.ms)},
      {"networks_ms", four_digits(p.kf.ms - p.kf.cost_volume_ms)},
      {"cost_volumes", p.kf.cost_volumes},
      {"cost_volume_ms", four_digits(p.kf.cost_volume_ms)},
      {"nets", {net(p.fb, 1), net(p.nb, e.nb_iterations), net(p.refine, e.nb_iterations)}}};
  io::Json speedups = io::Json::object();
  for (const perf::KernelSpeedup& k : board.speedups) speedups[k.kernel_class] = k.factor;
  io::Json j = {{"board", board.name},
                {"example", board.example},
                {"mca_cpu", board.mca_cpu},
                {"ghz", four_digits(board.ghz)},
                {"dram_gbs", four_digits(board.dram_gbs)},
                {"path", isa_name(board.loops.isa)},
                {"cores", board.cores},
                {"threads", board.threads},
                {"dram_total_gbs", four_digits(board.dram_total_gbs)},
                {"barrier_us", four_digits(board.barrier_us)},
                {"tracking_input_cycles", four_digits(board.tracking_input_cycles)},
                {"kernel_speedups", std::move(speedups)},
                {"model", std::move(model)},
                {"tracking", std::move(tracking)},
                {"keyframe", std::move(keyframe)},
                {"targets",
                 {{"tracking_fps_ge_30", p.fps >= 30},
                  {"tracking_fps_ge_60", p.fps >= 60},
                  {"keyframe_lt_500ms", p.kf.ms < 500},
                  {"keyframe_lt_1s", p.kf.ms < 1000}}}};
  std::fputs(io::json_document(j).c_str(), stdout);
}

void ops_table(const perf::NetProjection& n) {
  std::printf("\n%s, per op:\n\n", n.name.c_str());
  std::printf("| op | type | class | in | out | k | s | MMAC | compute ms | memory ms | ms |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const perf::OpProjection& op : n.ops) {
    const perf::LayerShape& l = op.shape;
    std::printf(
        "| %s | %s | %s | %dx%dx%d | %dx%dx%d | %dx%d | %dx%d | %.2f | %.3f | %.3f | %.3f |\n",
        l.name.c_str(), op_type_name(l.op), op.kernel_class.c_str(), l.h, l.w, l.cin, l.ho, l.wo,
        l.cout, l.kh, l.kw, l.sh, l.sw, static_cast<double>(op.macs) * 1e-6, op.compute_ms,
        op.memory_ms, op.ms);
  }
}

void print_needed(const perf::TrackingProjection& tr, double fps) {
  const Needed n = needed_for(tr, 1000.0 / fps);
  if (n.both <= 1) return;
  char nets[48] = "not enough alone", in[48] = "not enough alone";
  if (n.networks > 0) std::snprintf(nets, sizeof nets, "%.2fx faster", n.networks);
  if (n.inputs > 0) std::snprintf(in, sizeof in, "%.2fx faster", n.inputs);
  std::printf(
      "  needed for %.0f fps: networks %s (inputs as they are), or tracking inputs %s "
      "(networks as they are), or both %.2fx faster\n",
      fps, nets, in, n.both);
}

void print_text(const perf::Board& board, const perf::EdgeConfig& e, const std::string& model_desc,
                const Projection& p, bool ops) {
  std::printf(
      "projected on %s (%s), %d of %d cores (the engine's pool: layers split by rows / "
      "channel blocks, %.1f us per barrier), path %s, loops timed with llvm-mca -mcpu=%s, "
      "DRAM %.1f GB/s per core, %.1f GB/s shared\n",
      board.name, board.example, board.threads, board.cores, board.barrier_us,
      isa_name(board.loops.isa), board.mca_cpu, board.dram_gbs, board.dram_total_gbs);
  std::printf(
      "model: %s: width %g, %d labels, cost volume %dx%d x %d frames, %d "
      "tracking level(s) x %d pass(es), %d narrow-band iterations\n",
      model_desc.c_str(), e.width, e.labels, e.width_px, e.height_px, e.frames, e.tracking_levels,
      e.iterations, e.nb_iterations);
  for (const perf::KernelSpeedup& k : board.speedups) {
    std::printf("what-if: %s %.3gx faster than the loop table\n", k.kernel_class.c_str(), k.factor);
  }
  const auto runs = [&](int l) { return l < e.tracking_levels ? e.iterations : 0; };
  std::printf("\n| network | runs | MMAC | tile MMAC | compute ms | memory ms | ms per run |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (int l = 0; l < 3; ++l) net_row(p.levels[l], runs(l));
  net_row(p.fb, 1);
  net_row(p.nb, e.nb_iterations);
  net_row(p.refine, e.nb_iterations);
  if (ops) {
    for (int l = 0; l < e.tracking_levels; ++l) ops_table(p.levels[l]);
    ops_table(p.fb);
  }
  const perf::TrackingProjection& tr = p.tr;
  std::printf(
      "\ntracking frame: %.1f ms = %.1f fps (networks %.1f ms + tracking inputs %.1f ms, "
      "%.0f cycles per level pixel on one core)  [target >= 30 fps: %s; >= 60 fps: %s]\n",
      tr.ms, p.fps, tr.ms - tr.iterations * tr.input_ms, tr.iterations * tr.input_ms,
      board.tracking_input_cycles, p.fps >= 30 ? "met" : "NOT met",
      p.fps >= 60 ? "met" : "NOT met");
  print_needed(tr, 30);
  print_needed(tr, 60);
  const perf::KeyframeProjection& kf = p.kf;
  std::printf(
      "keyframe mapped: %.0f ms = networks %.0f ms (fixed band %.1f + %d x (narrow band "
      "%.1f + refine %.1f)) + %d cost volumes %.0f ms  [target < 500 ms: %s; < 1 s: %s]\n",
      kf.ms, kf.ms - kf.cost_volume_ms, p.fb.ms, kf.nb_iterations, p.nb.ms, p.refine.ms,
      kf.cost_volumes, kf.cost_volume_ms, kf.ms < 500 ? "met" : "NOT met",
      kf.ms < 1000 ? "met" : "NOT met");
}

}  // namespace

Status print_projection(const perf::Board& board, const perf::EdgeConfig& e,
                        const std::string& model_desc, bool json, bool ops) {
  Projection p;
  DEEPTAM_RETURN_IF_ERROR(project_all(board, e, &p));
  if (json) {
    print_json(board, e, model_desc, p, ops);
  } else {
    print_text(board, e, model_desc, p, ops);
  }
  return Status::kOk;
}

}  // namespace cli
}  // namespace deeptam
