// Clean stops on SIGINT and SIGTERM for the long-running commands (run, simulate, render,
// quantize): the first signal asks the command to stop after the unit of work in hand (a
// frame, a sample), write everything and exit with 128 + the signal (130, 143); a second one
// exits at once. Files already on disk are whole either way (host/io/durable_file.h).
#ifndef DEEPTAM_CLI_STOP_SIGNAL_H_
#define DEEPTAM_CLI_STOP_SIGNAL_H_

#include <string>

#include "deeptam/status.h"

namespace deeptam {
namespace cli {

/// Installs the handlers (idempotent).
void install_stop_handler();

/// 0 while no stop was asked for, else the first signal's number (SIGINT, SIGTERM).
int stop_signal();

/// "SIGINT", "SIGTERM" or "signal N".
const char* stop_signal_name(int sig);

/// The exit code of a command stopped by `sig`: 128 + sig.
inline int stop_exit_code(int sig) { return 128 + sig; }

/// A command's exit code once its work loop is left: 0 when no stop was asked for; else it
/// prints the one line "TOOL: SIGTERM: stopped WHERE" (e.g. "after 141 frames; ...") and
/// returns stop_exit_code().
int stopped_exit(const char* tool, const std::string& where);

/// For commands that return Status (cli/status_exit.h): when a stop was asked for, prints the
/// same line as stopped_exit() and records the signal as the command's end, which exit_code()
/// turns into 128 + the signal. kOk either way.
Status report_stop(const char* tool, const std::string& where);

/// The signal report_stop() recorded, 0 when the command was not stopped.
int reported_stop();

}  // namespace cli
}  // namespace deeptam

#endif  // DEEPTAM_CLI_STOP_SIGNAL_H_
