// Threads for the engine: the interface lib/ calls (ThreadPool) and the pool ports/cpu provides
// (WorkerPool). lib/ never creates a thread: the caller creates one pool at start-up and hands it
// to every Engine (EngineOptions::pool), and Engine::run() splits each layer's output into tiles
// over the pool's workers.
//
//   deeptam::WorkerPool pool;
//   DEEPTAM_RETURN_IF_ERROR(pool.start(deeptam::available_cores()));  // threads created here, once
//   deeptam::EngineOptions opt;
//   opt.threads = pool.num_threads();
//   opt.pool = &pool;
//   ... required_arena_bytes(model, kernels, isa, opt, &req); engine.init(..., opt);
//
// Synchronisation (what WorkerPool chose, and why):
//  - One wake-up per Engine::run(), not per layer: run() hands the whole op list to every
//    worker once, and the workers walk it together.
//  - Between layers: barrier(), a sense-reversing counter of atomics. No lock and no heap; a
//    worker spins (pause / yield instruction) a few microseconds, then calls sched_yield() while
//    it waits, so a machine with more threads than free cores still makes progress.
//  - Between runs, an idle worker spins briefly on the run counter, then sleeps in a Linux futex
//    on it; run() issues the futex wake only when a worker is asleep. No mutex anywhere.
#ifndef DEEPTAM_THREAD_POOL_H_
#define DEEPTAM_THREAD_POOL_H_

#include <atomic>
#include <cstdint>

#include "deeptam/status.h"

namespace deeptam {

/// Most threads (workers including the caller) a pool or an engine plan may have.
constexpr int32_t kMaxThreads = 64;

/// What the engine needs from a pool. Implementations must make run() and barrier() free of heap
/// allocation and locks.
class ThreadPool {
 public:
  using Task = void (*)(void* ctx, int32_t worker);
  /// Workers, the calling thread included (>= 1).
  virtual int32_t num_threads() const = 0;
  /// Runs task(ctx, w) once for every worker w in [0, num_threads()), w == 0 on the calling
  /// thread, and returns when all have returned. Not reentrant: one run() at a time per pool.
  virtual void run(Task task, void* ctx) = 0;
  /// Called by every worker inside run(): returns once all num_threads() workers have called
  /// it. Memory written by any worker before the barrier is visible to all after it.
  virtual void barrier(int32_t worker) = 0;

 protected:
  ~ThreadPool() = default;
};

/// One task at a time on a thread other than the caller's: what DeepTamSystem needs to map a
/// keyframe while the caller goes on tracking (SystemOptions::mapping_runner). Implementations
/// must make start(), finished() and wait() free of heap allocation and locks.
class BackgroundRunner {
 public:
  using Task = void (*)(void* ctx);
  /// Starts task(ctx) on the runner's thread and returns at once. One task at a time: the
  /// previous one must have been waited for.
  virtual void start(Task task, void* ctx) = 0;
  /// True once the started task has returned (its writes are visible to the caller then);
  /// true when none was started. Never blocks.
  virtual bool finished() const = 0;
  /// Returns once the started task has returned (at once when it has, or none was started).
  virtual void wait() = 0;

 protected:
  ~BackgroundRunner() = default;
};

/// Cores this process may run on (sched_getaffinity), at least 1.
int32_t available_cores();

/// The pool of ports/cpu: num_threads() - 1 POSIX threads started once by start(), plus the
/// caller. Not copyable or movable; the destructor stops and joins the threads.
class WorkerPool final : public ThreadPool {
 public:
  WorkerPool() = default;
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  /// Starts threads - 1 worker threads. kInvalidArgument for threads outside [1, kMaxThreads]
  /// or a second start(); kDeviceError when the OS refuses a thread (those started are stopped).
  Status start(int32_t threads);

  int32_t num_threads() const override { return threads_; }
  void run(Task task, void* ctx) override;
  void barrier(int32_t worker) override;

  /// Implementation detail: the entry point of a worker thread.
  void worker_loop(int32_t worker);

 private:
  void stop();

  int32_t threads_ = 1;
  int32_t started_ = 0;                 // worker threads running
  uint64_t handles_[kMaxThreads] = {};  // pthread_t of workers 1..started_
  Task task_ = nullptr;
  void* ctx_ = nullptr;
  bool stopping_ = false;
  // Each on its own cache line: written by different threads at different times.
  alignas(64) std::atomic<uint32_t> run_generation_{0};  // futex word: bumped per run()
  alignas(64) std::atomic<int32_t> sleepers_{0};
  alignas(64) std::atomic<int32_t> finished_{0};  // workers done with the current run
  alignas(64) std::atomic<int32_t> arrived_{0};   // barrier
  alignas(64) std::atomic<uint32_t> barrier_generation_{0};
};

/// The runner of ports/cpu: one POSIX thread started once by start_thread(), woken through an
/// atomic counter (futex when it sleeps), as WorkerPool's workers. Not copyable or movable; the
/// destructor waits for a running task, then stops and joins the thread.
class BackgroundThread final : public BackgroundRunner {
 public:
  BackgroundThread() = default;
  ~BackgroundThread();
  BackgroundThread(const BackgroundThread&) = delete;
  BackgroundThread& operator=(const BackgroundThread&) = delete;

  /// Starts the thread. kInvalidArgument for a second call; kDeviceError when the OS refuses.
  Status start_thread();
  bool running() const { return started_; }

  /// start() before start_thread() runs the task on the calling thread (a runner that is not
  /// running yet still runs what it is given).
  void start(Task task, void* ctx) override;
  bool finished() const override;
  void wait() override;

  /// Implementation detail: the entry point of the thread.
  void thread_loop();

 private:
  bool started_ = false;
  uint64_t handle_ = 0;  // pthread_t
  Task task_ = nullptr;
  void* ctx_ = nullptr;
  bool stopping_ = false;
  alignas(64) std::atomic<uint32_t> requested_{0};  // futex word of the thread: tasks started
  alignas(64) std::atomic<uint32_t> completed_{0};  // futex word of wait(): tasks returned
  alignas(64) std::atomic<int32_t> waiters_{0};
};

}  // namespace deeptam

#endif  // DEEPTAM_THREAD_POOL_H_
