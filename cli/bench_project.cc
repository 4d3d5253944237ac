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
  *edge = o.edge;
  return apply_project_model(o, tool, edge, model_desc);
}

Status print_projection(const perf::Board& b, const perf::EdgeConfig& e,
                        const std::string& model_desc, bool json) {
  const char* tool = "deeptam bench";
  const perf::Board* board = &b;
  perf::NetProjection levels[3], fb, nb, refine;
  for (int l = 0; l < 3; ++l) {
    DEEPTAM_RETURN_IF_ERROR(
        project_edge_network("tracking" + std::to_string(l + 1), e, *board, tool, &levels[l]));
  }
  DEEPTAM_RETURN_IF_ERROR(project_edge_network("mapping_fb", e, *board, tool, &fb));
  DEEPTAM_RETURN_IF_ERROR(project_edge_network("mapping_nb", e, *board, tool, &nb));
  DEEPTAM_RETURN_IF_ERROR(project_edge_network("mapping_refine", e, *board, tool, &refine));
  const perf::TrackingProjection tr = perf::project_tracking(
      levels, *board, e.width_px, e.height_px, e.iterations, e.tracking_levels);
  const perf::KeyframeProjection kf =
      perf::project_keyframe(fb, nb, refine, *board, e.nb_iterations, e.cost_volumes(), e.labels,
                             e.width_px, e.height_px, e.frames);
  const double fps = tr.ms > 0 ? 1000.0 / tr.ms : 0;
  const auto runs = [&](int l) { return l < e.tracking_levels ? e.iterations : 0; };
  const double kf_nets = kf.ms - kf.cost_volume_ms;
  if (json) {
    io::Json model = {
        {"source", model_desc},
        {"width", four_digits(e.width)},
        {"labels", e.labels},
        {"cost_volume", std::to_string(e.width_px) + "x" + std::to_string(e.height_px)},
        {"frames", e.frames},
        {"tracking_levels", e.tracking_levels},
        {"iterations", e.iterations},
        {"nb_iterations", e.nb_iterations}};
    io::Json tracking = {{"ms", four_digits(tr.ms)},
                         {"fps", four_digits(fps)},
                         {"input_ms", four_digits(tr.input_ms)},
                         {"nets",
                          {net_json(levels[0], runs(0)), net_json(levels[1], runs(1)),
                           net_json(levels[2], runs(2))}}};
    io::Json keyframe = {
        {"ms", four_digits(kf.ms)},
        {"networks_ms", four_digits(kf_nets)},
        {"cost_volumes", kf.cost_volumes},
        {"cost_volume_ms", four_digits(kf.cost_volume_ms)},
        {"nets",
         {net_json(fb, 1), net_json(nb, e.nb_iterations), net_json(refine, e.nb_iterations)}}};
    io::Json j = {
        {"board", board->name},
        {"example", board->example},
        {"mca_cpu", board->mca_cpu},
        {"ghz", four_digits(board->ghz)},
        {"dram_gbs", four_digits(board->dram_gbs)},
        {"path", isa_name(board->loops.isa)},
        {"cores", board->cores},
        {"threads", board->threads},
        {"dram_total_gbs", four_digits(board->dram_total_gbs)},
        {"barrier_us", four_digits(board->barrier_us)},
        {"model", std::move(model)},
        {"tracking", std::move(tracking)},
        {"keyframe", std::move(keyframe)},
        {"targets", {{"tracking_fps_ge_30", fps >= 30}, {"keyframe_lt_1s", kf.ms < 1000}}}};
    std::fputs(io::json_document(j).c_str(), stdout);
    return Status::kOk;
  }
  std::printf(
      "projected on %s (%s), %d of %d cores (the engine's pool: layers split by rows / "
      "channel blocks, %.1f us per barrier), path %s, loops timed with llvm-mca -mcpu=%s, "
      "DRAM %.1f GB/s per core, %.1f GB/s shared\n",
      board->name, board->example, board->threads, board->cores, board->barrier_us,
      isa_name(board->loops.isa), board->mca_cpu, board->dram_gbs, board->dram_total_gbs);
  std::printf(
      "model: %s: width %g, %d labels, cost volume %dx%d x %d frames, %d "
      "tracking level(s) x %d pass(es), %d narrow-band iterations\n\n",
      model_desc.c_str(), e.width, e.labels, e.width_px, e.height_px, e.frames, e.tracking_levels,
      e.iterations, e.nb_iterations);
  std::printf("| network | runs | MMAC | tile MMAC | compute ms | memory ms | ms per run |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (int l = 0; l < 3; ++l) net_row(levels[l], runs(l));
  net_row(fb, 1);
  net_row(nb, e.nb_iterations);
  net_row(refine, e.nb_iterations);
  std::printf(
      "\ntracking frame: %.1f ms = %.1f fps (networks %.1f ms + tracking inputs %.1f ms)"
      "  [target >= 30 fps: %s]\n",
      tr.ms, fps, tr.ms - tr.iterations * tr.input_ms, tr.iterations * tr.input_ms,
      fps >= 30 ? "met" : "NOT met");
  std::printf(
      "keyframe mapped: %.0f ms = networks %.0f ms (fixed band %.1f + %d x (narrow band "
      "%.1f + refine %.1f)) + %d cost volumes %.0f ms  [target < 1 s: %s]\n",
      kf.ms, kf_nets, fb.ms, kf.nb_iterations, nb.ms, refine.ms, kf.cost_volumes, kf.cost_volume_ms,
      kf.ms < 1000 ? "met" : "NOT met");
  return Status::kOk;
}

}  // namespace cli
}  // namespace deeptam
