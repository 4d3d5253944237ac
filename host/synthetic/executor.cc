// ThreadPool: persistent workers woken per parallel_for; tasks are claimed with an atomic counter.
#include "host/synthetic/executor.h"

#include <thread>

#include "host/synthetic/heap_array.h"

namespace deeptam {
namespace synthetic {

struct ThreadPool::Impl {
  std::mutex mu;
  std::condition_variable wake, done;
  HeapArray<std::thread> workers;
  uint64_t generation = 0;
  bool stop = false;
  int active = 0;
  TaskFn fn = nullptr;
  void* ctx = nullptr;
  int n = 0;
  std::atomic<int> next{0};
};

ThreadPool::ThreadPool(int threads)
    : impl_(std::make_unique<Impl>()), threads_(threads < 1 ? 1 : threads) {
  impl_->workers.resize(static_cast<size_t>(threads_ - 1));
  for (std::thread& t : impl_->workers) t = std::thread([this] { worker_loop(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->stop = true;
  }
  impl_->wake.notify_all();
  for (std::thread& t : impl_->workers) t.join();
}

void ThreadPool::run_tasks() {
  for (;;) {
    const int i = impl_->next.fetch_add(1, std::memory_order_relaxed);
    if (i >= impl_->n) break;
    impl_->fn(impl_->ctx, i);
  }
}

void ThreadPool::worker_loop() {
  uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(impl_->mu);
      impl_->wake.wait(lock, [&] { return impl_->stop || impl_->generation != seen; });
      if (impl_->stop) return;
      seen = impl_->generation;
      ++impl_->active;
    }
    run_tasks();
    {
      std::lock_guard<std::mutex> lock(impl_->mu);
      --impl_->active;
    }
    impl_->done.notify_all();
  }
}

void ThreadPool::parallel_for(int n, TaskFn fn, void* ctx) {
  if (threads_ == 1 || n <= 1) {
    for (int i = 0; i < n; ++i) fn(ctx, i);
    return;
  }
  {
    // A worker that woke late for the previous call may still be leaving run_tasks().
    std::unique_lock<std::mutex> lock(impl_->mu);
    impl_->done.wait(lock, [&] { return impl_->active == 0; });
    impl_->fn = fn;
    impl_->ctx = ctx;
    impl_->n = n;
    impl_->next.store(0, std::memory_order_relaxed);
    ++impl_->generation;
  }
  impl_->wake.notify_all();
  run_tasks();
  // Wait until no worker is still inside run_tasks() for this generation.
  std::unique_lock<std::mutex> lock(impl_->mu);
  impl_->done.wait(lock, [&] { return impl_->active == 0 && impl_->next.load() >= n; });
}

}  // namespace synthetic
}  // namespace deeptam
