// deeptam bench --mapping (cli/bench_mapping.cc): the cost row of every reduced mapping
// configuration. docs/mapping.md "Cost rows per keyframe".
#ifndef DEEPTAM_CLI_BENCH_MAPPING_H_
#define DEEPTAM_CLI_BENCH_MAPPING_H_

#include <string>

#include "deeptam/status.h"

namespace CLI {
class App;
}

namespace deeptam {
namespace cli {

struct MappingBenchOptions {
  bool enabled = false;   ///< --mapping
  double width = 1.0;     ///< network width multiplier (1.0 = the original networks)
  int repeats = 3;        ///< timed keyframes per configuration (median)
  int nb_iterations = 3;  ///< narrow-band iterations per keyframe
  std::string labels = "32,16,8";
  std::string resolutions = "full,half";
  std::string frames = "1,3,10";
};

/// Adds --mapping and its options to the bench subcommand.
void add_bench_mapping_options(CLI::App* cmd, MappingBenchOptions* o);

/// Runs the mapping benchmark (json: one JSON object on stdout; isa: force a kernel path).
/// The error is printed where it happens.
Status run_bench_mapping(const MappingBenchOptions& o, bool json, const std::string& isa);

}  // namespace cli
}  // namespace deeptam

#endif  // DEEPTAM_CLI_BENCH_MAPPING_H_
