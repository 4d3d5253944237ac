// Injected parallelism for the renderer: work is split into a fixed set of tasks (row bands), so
// the result never depends on how many threads run them.
#ifndef DEEPTAM_HOST_SYNTHETIC_EXECUTOR_H_
#define DEEPTAM_HOST_SYNTHETIC_EXECUTOR_H_

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>

namespace deeptam {
namespace synthetic {

/// Runs fn(ctx, i) for i in [0, n), in any order and on any thread; returns when all are done.
class Executor {
 public:
  using TaskFn = void (*)(void* ctx, int task);
  virtual ~Executor() = default;
  virtual int threads() const = 0;
  virtual void parallel_for(int n, TaskFn fn, void* ctx) = 0;
};

/// Runs every task on the calling thread.
class SerialExecutor final : public Executor {
 public:
  int threads() const override { return 1; }
  void parallel_for(int n, TaskFn fn, void* ctx) override {
    for (int i = 0; i < n; ++i) fn(ctx, i);
  }
};

/// A fixed pool of `threads - 1` workers plus the calling thread, started once. Host/board code
/// (std::thread); lib/ code receives an Executor instead. Not reentrant: one parallel_for at a
/// time.
class ThreadPool final : public Executor {
 public:
  explicit ThreadPool(int threads);
  ~ThreadPool() override;
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  int threads() const override { return threads_; }
  void parallel_for(int n, TaskFn fn, void* ctx) override;

 private:
  struct Impl;
  void worker_loop();
  void run_tasks();
  std::unique_ptr<Impl> impl_;
  int threads_;
};

}  // namespace synthetic
}  // namespace deeptam

#endif  // DEEPTAM_HOST_SYNTHETIC_EXECUTOR_H_
