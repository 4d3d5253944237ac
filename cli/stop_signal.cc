#include "cli/stop_signal.h"

#include <unistd.h>

#include <csignal>
#include <cstdio>

namespace deeptam {
namespace cli {
namespace {

volatile std::sig_atomic_t g_signal = 0;
int g_reported = 0;

void on_stop_signal(int sig) {
  if (g_signal != 0) _exit(stop_exit_code(sig));  // the second signal: at once
  g_signal = sig;
}

}  // namespace

void install_stop_handler() {
  struct sigaction sa = {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;  // a read in progress completes; the loop checks between frames
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

int stop_signal() { return g_signal; }

const char* stop_signal_name(int sig) {
  if (sig == SIGINT) return "SIGINT";
  if (sig == SIGTERM) return "SIGTERM";
  static char other[32];
  std::snprintf(other, sizeof other, "signal %d", sig);
  return other;
}

Status report_stop(const char* tool, const std::string& where) {
  const int sig = stop_signal();
  if (sig == 0) return Status::kOk;
  std::fprintf(stderr, "%s: %s: stopped %s\n", tool, stop_signal_name(sig), where.c_str());
  g_reported = sig;
  return Status::kOk;
}

int reported_stop() { return g_reported; }

int stopped_exit(const char* tool, const std::string& where) {
  (void)report_stop(tool, where);
  return g_reported != 0 ? stop_exit_code(g_reported) : 0;
}

}  // namespace cli
}  // namespace deeptam
