// Subcommands of the `deeptam` program. Each cmd_<name>.cc defines one add_<name>_command().
#ifndef DEEPTAM_CLI_COMMANDS_H_
#define DEEPTAM_CLI_COMMANDS_H_

namespace CLI {
class App;
}

namespace deeptam {
namespace cli {

void add_info_command(CLI::App& app);
void add_demo_command(CLI::App& app);
void add_render_command(CLI::App& app);
void add_eval_command(CLI::App& app);
void add_convert_command(CLI::App& app);
void add_quantize_command(CLI::App& app);
void add_run_command(CLI::App& app);
void add_bench_command(CLI::App& app);
void add_simulate_command(CLI::App& app);
void add_exec_command(CLI::App& app);

}  // namespace cli
}  // namespace deeptam

#endif  // DEEPTAM_CLI_COMMANDS_H_
