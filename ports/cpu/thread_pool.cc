// WorkerPool: POSIX threads started once; run() wakes them through an atomic run counter (futex
// only when one sleeps) and barrier() is a sense-reversing atomic counter. No locks, no heap after
// start(). BackgroundThread: one POSIX thread for one task at a time, woken the same way. See
// deeptam/thread_pool.h for why.
#include "deeptam/thread_pool.h"

#include <pthread.h>
#include <sched.h>

#include <climits>
#include <cstring>

#include <unistd.h>
#if defined(__linux__)
#include <linux/futex.h>
#include <sys/syscall.h>
#endif

namespace deeptam {
namespace {

// Spins before a worker waiting at a barrier (or run() waiting for the workers) calls
// sched_yield, then once per further spin: a few microseconds (a pause is ~10-140 cycles). On a
// quiet machine the yield returns at once (nothing else to run); on one with more threads than
// free cores it lets the descheduled worker everyone waits for run sooner.
constexpr int32_t kSpinsBeforeYield = 256;
// Spins of an idle worker on the run counter before it sleeps in the futex: some 10-100 us,
// about the gap between two network runs of a tracking frame.
constexpr int32_t kSpinsBeforeSleep = 4000;

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__) || defined(__arm__)
  __asm__ volatile("yield" ::: "memory");
#endif
}

void futex_wait(std::atomic<uint32_t>* word, uint32_t expected) {
#if defined(__linux__)
  static_assert(sizeof(std::atomic<uint32_t>) == sizeof(uint32_t), "futex word");
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(word), FUTEX_WAIT_PRIVATE, expected, nullptr,
          nullptr, 0);
#else
  static_cast<void>(word);
  static_cast<void>(expected);
  sched_yield();
#endif
}

void futex_wake_all(std::atomic<uint32_t>* word) {
#if defined(__linux__)
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(word), FUTEX_WAKE_PRIVATE, INT_MAX, nullptr,
          nullptr, 0);
#else
  static_cast<void>(word);
#endif
}

struct StartArgs {
  WorkerPool* pool;
  int32_t worker;
};

void* thread_main(void* p) {
  StartArgs* args = static_cast<StartArgs*>(p);
  const StartArgs a = *args;
  __atomic_store_n(&args->pool, nullptr, __ATOMIC_RELEASE);  // start() may reuse its frame now
  a.pool->worker_loop(a.worker);
  return nullptr;
}

void* background_main(void* p) {
  static_cast<BackgroundThread*>(p)->thread_loop();
  return nullptr;
}

}  // namespace

int32_t available_cores() {
#if defined(__linux__)
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) {
    const int n = CPU_COUNT(&set);
    if (n >= 1) return n;
  }
#endif
  const long n = sysconf(_SC_NPROCESSORS_ONLN);
  return n >= 1 ? static_cast<int32_t>(n) : 1;
}

Status WorkerPool::start(int32_t threads) {
  if (threads < 1 || threads > kMaxThreads || started_ > 0 || threads_ > 1) {
    return Status::kInvalidArgument;
  }
  threads_ = threads;
  for (int32_t w = 1; w < threads; ++w) {
    StartArgs args{this, w};
    pthread_t t;
    if (pthread_create(&t, nullptr, thread_main, &args) != 0) {
      stop();
      threads_ = 1;
      return Status::kDeviceError;
    }
    static_assert(sizeof(pthread_t) <= sizeof(uint64_t), "pthread_t fits the handle array");
    std::memcpy(&handles_[w], &t, sizeof t);
    ++started_;
    // Wait until the thread has copied its arguments off this stack frame.
    while (__atomic_load_n(&args.pool, __ATOMIC_ACQUIRE) != nullptr) cpu_relax();
  }
  return Status::kOk;
}

WorkerPool::~WorkerPool() { stop(); }

void WorkerPool::stop() {
  if (started_ == 0) return;
  stopping_ = true;
  run_generation_.fetch_add(1, std::memory_order_seq_cst);
  futex_wake_all(&run_generation_);
  for (int32_t w = 1; w <= started_; ++w) {
    pthread_t t;
    std::memcpy(&t, &handles_[w], sizeof t);
    pthread_join(t, nullptr);
  }
  started_ = 0;
}

void WorkerPool::worker_loop(int32_t worker) {
  uint32_t seen = 0;
  for (;;) {
    // Idle: spin on the run counter, then sleep on it.
    uint32_t now = run_generation_.load(std::memory_order_acquire);
    for (int32_t i = 0; now == seen && i < kSpinsBeforeSleep; ++i) {
      cpu_relax();
      now = run_generation_.load(std::memory_order_acquire);
    }
    if (now == seen) {
      sleepers_.fetch_add(1, std::memory_order_seq_cst);
      while ((now = run_generation_.load(std::memory_order_seq_cst)) == seen) {
        futex_wait(&run_generation_, seen);
      }
      sleepers_.fetch_sub(1, std::memory_order_relaxed);
    }
    seen = now;
    if (stopping_) return;
    task_(ctx_, worker);
    finished_.fetch_add(1, std::memory_order_acq_rel);
  }
}

void WorkerPool::run(Task task, void* ctx) {
  if (threads_ == 1) {
    task(ctx, 0);
    return;
  }
  task_ = task;
  ctx_ = ctx;
  finished_.store(0, std::memory_order_relaxed);
  // seq_cst pairs with the sleeper's increment: either we see it and wake, or it sees the new
  // generation before it waits.
  run_generation_.fetch_add(1, std::memory_order_seq_cst);
  if (sleepers_.load(std::memory_order_seq_cst) > 0) futex_wake_all(&run_generation_);
  task(ctx, 0);
  for (int32_t spins = 0; finished_.load(std::memory_order_acquire) != threads_ - 1;) {
    if (spins < kSpinsBeforeYield) {
      cpu_relax();
      ++spins;
    } else {
      sched_yield();
    }
  }
}

void WorkerPool::barrier(int32_t worker) {
  static_cast<void>(worker);
  if (threads_ == 1) return;
  const uint32_t gen = barrier_generation_.load(std::memory_order_acquire);
  if (arrived_.fetch_add(1, std::memory_order_acq_rel) == threads_ - 1) {
    arrived_.store(0, std::memory_order_relaxed);
    barrier_generation_.store(gen + 1, std::memory_order_release);
    return;
  }
  for (int32_t spins = 0; barrier_generation_.load(std::memory_order_acquire) == gen;) {
    if (spins < kSpinsBeforeYield) {
      cpu_relax();
      ++spins;
    } else {
      sched_yield();
    }
  }
}

// ---- BackgroundThread -----------------------------------------------------------------------

Status BackgroundThread::start_thread() {
  if (started_) return Status::kInvalidArgument;
  pthread_t t;
  if (pthread_create(&t, nullptr, background_main, this) != 0) return Status::kDeviceError;
  static_assert(sizeof(pthread_t) <= sizeof(uint64_t), "pthread_t fits the handle");
  std::memcpy(&handle_, &t, sizeof t);
  started_ = true;
  return Status::kOk;
}

BackgroundThread::~BackgroundThread() {
  if (!started_) return;
  wait();
  stopping_ = true;
  requested_.fetch_add(1, std::memory_order_seq_cst);
  futex_wake_all(&requested_);
  pthread_t t;
  std::memcpy(&t, &handle_, sizeof t);
  pthread_join(t, nullptr);
}

void BackgroundThread::thread_loop() {
  uint32_t seen = 0;
  for (;;) {
    // Tasks are rare (a keyframe every few frames): sleep at once, no spinning.
    uint32_t now;
    while ((now = requested_.load(std::memory_order_acquire)) == seen) {
      futex_wait(&requested_, seen);
    }
    seen = now;
    if (stopping_) return;
    task_(ctx_);
    // seq_cst pairs with wait()'s increment of waiters_: either the waiter is seen and woken, or
    // it sees the completion before it sleeps.
    completed_.store(now, std::memory_order_seq_cst);
    if (waiters_.load(std::memory_order_seq_cst) > 0) futex_wake_all(&completed_);
  }
}

void BackgroundThread::start(Task task, void* ctx) {
  if (!started_) {
    task(ctx);
    return;
  }
  task_ = task;
  ctx_ = ctx;
  requested_.fetch_add(1, std::memory_order_seq_cst);
  futex_wake_all(&requested_);
}

bool BackgroundThread::finished() const {
  return completed_.load(std::memory_order_acquire) == requested_.load(std::memory_order_relaxed);
}

void BackgroundThread::wait() {
  const uint32_t target = requested_.load(std::memory_order_relaxed);
  for (int32_t i = 0; i < kSpinsBeforeYield; ++i) {
    if (completed_.load(std::memory_order_acquire) == target) return;
    cpu_relax();
  }
  waiters_.fetch_add(1, std::memory_order_seq_cst);
  uint32_t now;
  while ((now = completed_.load(std::memory_order_seq_cst)) != target) futex_wait(&completed_, now);
  waiters_.fetch_sub(1, std::memory_order_relaxed);
}

}  // namespace deeptam
