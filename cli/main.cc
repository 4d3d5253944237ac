// The `deeptam` command-line program.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>

#include "cli/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"deeptam: int8 DeepTAM tracking and mapping for edge boards"};
  app.set_version_flag("--version", std::string("deeptam ") + DEEPTAM_VERSION_STRING);
  app.require_subcommand(1);
  deeptam::cli::add_info_command(app);
  deeptam::cli::add_demo_command(app);
  deeptam::cli::add_render_command(app);
  deeptam::cli::add_eval_command(app);
  deeptam::cli::add_convert_command(app);
  deeptam::cli::add_exec_command(app);
  deeptam::cli::add_quantize_command(app);
  deeptam::cli::add_run_command(app);
  deeptam::cli::add_bench_command(app);
  deeptam::cli::add_simulate_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "deeptam: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
