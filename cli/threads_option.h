// --threads N of the commands that run engines (run, bench, simulate): one WorkerPool per
// process, started on first use and handed to every engine through EngineOptions.
#ifndef DEEPTAM_CLI_THREADS_OPTION_H_
#define DEEPTAM_CLI_THREADS_OPTION_H_

#include <cstdint>
#include <string>

#include "deeptam/engine.h"
#include "deeptam/thread_pool.h"

namespace deeptam {
namespace cli {

/// The --threads help text (one wording for every command).
constexpr const char* kThreadsHelp =
    "Threads each layer (and cost volume) is split over; 0 = the cores available. Results are "
    "identical for any count";

/// --threads `requested` (0: the cores this process may run on) as a count.
inline int32_t resolve_threads(int requested) {
  return requested > 0 ? static_cast<int32_t>(requested) : available_cores();
}

/// The process's pool with `threads` workers: started on the first call; a later call with
/// another count is an error. nullptr (and *error) when the count is out of range or the OS
/// refuses a thread.
inline WorkerPool* process_pool(int32_t threads, std::string* error) {
  static WorkerPool pool;
  static int32_t started = 0;
  if (started == 0) {
    if (threads < 1 || threads > kMaxThreads) {
      *error =
          "--threads " + std::to_string(threads) + " is outside 1.." + std::to_string(kMaxThreads);
      return nullptr;
    }
    if (pool.start(threads) != Status::kOk) {
      *error = "cannot start " + std::to_string(threads) + " threads";
      return nullptr;
    }
    started = threads;
  }
  if (started != threads) {
    *error = "the thread pool has " + std::to_string(started) + " threads, not " +
             std::to_string(threads);
    return nullptr;
  }
  return &pool;
}

/// Sets engine->threads and engine->pool for --threads `requested`. False (and *error) on a bad
/// count.
inline bool set_engine_threads(int requested, EngineOptions* engine, std::string* error) {
  if (requested < 0) {
    *error = "--threads " + std::to_string(requested) + " is negative";
    return false;
  }
  const int32_t threads = resolve_threads(requested);
  WorkerPool* pool = process_pool(threads, error);
  if (pool == nullptr) return false;
  engine->threads = threads;
  engine->pool = threads > 1 ? pool : nullptr;
  return true;
}

}  // namespace cli
}  // namespace deeptam

#endif  // DEEPTAM_CLI_THREADS_OPTION_H_
