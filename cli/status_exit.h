// How a `deeptam` command reports: its functions return Status after printing the error as
// one line "TOOL: WHAT: MESSAGE" (the messages of docs/errors.md), and the command maps the
// final Status to the process's exit code.
#ifndef DEEPTAM_CLI_STATUS_EXIT_H_
#define DEEPTAM_CLI_STATUS_EXIT_H_

#include <cstdio>
#include <string>

#include "cli/stop_signal.h"
#include "deeptam/status.h"

namespace deeptam {
namespace cli {

/// Prints "TOOL: WHAT: MESSAGE" on stderr and returns `s` (an error).
inline Status fail(const char* tool, const char* what, const std::string& msg,
                   Status s = Status::kInvalidArgument) {
  std::fprintf(stderr, "%s: %s: %s\n", tool, what, msg.c_str());
  return s;
}

/// Prints "TOOL: MESSAGE" on stderr and returns `s` (an error).
inline Status fail(const char* tool, const std::string& msg, Status s = Status::kInvalidArgument) {
  std::fprintf(stderr, "%s: %s\n", tool, msg.c_str());
  return s;
}

/// The exit code of a command that returned `s`: 1 after an error; else 128 + the signal when
/// the command stopped early for it (report_stop(): SIGINT 130, SIGTERM 143), else 0.
inline int exit_code(Status s) {
  if (s != Status::kOk) return 1;
  const int sig = reported_stop();
  return sig != 0 ? stop_exit_code(sig) : 0;
}

}  // namespace cli
}  // namespace deeptam

#endif  // DEEPTAM_CLI_STATUS_EXIT_H_
