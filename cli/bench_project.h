// `deeptam bench --project BOARD`: projected single-core time of the edge default model on a
// Cortex-A board through the performance model that `deeptam simulate` uses
// (host/perf_model/perf_model.h). Options and run live here; cli/cmd_bench.cc calls them.
#ifndef DEEPTAM_CLI_BENCH_PROJECT_H_
#define DEEPTAM_CLI_BENCH_PROJECT_H_

#include <string>
#include <vector>

#include "deeptam/status.h"
#include "host/perf_model/perf_model.h"

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace deeptam {
namespace cli {

struct ProjectBenchOptions {
  std::string board;  ///< empty: --project not given
  /// Shipped model NAME or folder whose pipeline shape (tracking levels, passes, fixed band
  /// only) is projected; empty: the full three-level pipeline of `edge`.
  std::string model = "deeptam-edge";
  perf::EdgeConfig edge;
  int threads = 1;   ///< bench --threads: workers of the engine's pool on the board (1..cores)
  bool ops = false;  ///< --project-ops: every op of every projected network (table or JSON)
  /// --project-kernel CLASS=FACTOR (repeatable): what-if speed-ups (perf::Board::speedups).
  std::vector<std::string> kernels;
  CLI::Option* nb_iterations_option = nullptr;  ///< to tell a given value from the default
  CLI::Option* width_option = nullptr;          ///< (width and labels come from the model)
  CLI::Option* labels_option = nullptr;
};

void add_bench_project_options(CLI::App* cmd, ProjectBenchOptions* o);

/// The options' board (on --threads of its cores) and edge configuration (the --project-model's
/// pipeline shape). kInvalidArgument after printing what is wrong with them.
Status resolve_project(const ProjectBenchOptions& o, perf::Board* board, perf::EdgeConfig* edge,
                       std::string* model_desc);

/// Prints the projection (a table, or one JSON object); the error printed where it happens.
Status print_projection(const perf::Board& board, const perf::EdgeConfig& edge,
                        const std::string& model_desc, bool json, bool ops = false);

/// The float graph of `arch` (tracking1..3, mapping_fb / _nb / _refine) at `e`'s width, labels
/// and mapping resolution, projected on `board` as its int8 model. The error is printed with
/// `tool` as prefix.
Status project_edge_network(const std::string& arch, const perf::EdgeConfig& e,
                            const perf::Board& board, const char* tool, perf::NetProjection* out);

}  // namespace cli
}  // namespace deeptam

#endif  // DEEPTAM_CLI_BENCH_PROJECT_H_
