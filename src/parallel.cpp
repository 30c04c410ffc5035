// A minimal parallel-for over independent indices, with dynamic chunks (per-index costs vary:
// some closest-point queries walk much more of the tree than others). The extra threads are kept
// between calls: a transfer makes some twenty-five parallel loops, and starting and joining a
// thread for each cost about 50 microseconds a loop on the 2-core machine here, a few percent of
// a small transfer at 2 threads. Which index a thread takes never changes a result.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "transfer_internal.h"

namespace uvp {
namespace detail {

unsigned threadCount(int threads) {
  return threads > 0 ? unsigned(threads) : std::max(1u, std::thread::hardware_concurrency());
}

namespace {

// Which share of a loop's range this thread takes first: 0 for a caller, 1 + its index for a
// pool thread.
thread_local unsigned poolSlot = 0;

// Sleeping threads that run one loop at a time. A loop that finds the pool in use (a loop
// started inside another loop's body, or from a second thread of the caller's) starts threads of
// its own instead, as does a forked child (the pool's threads are not in it).
class WorkerPool {
 public:
  static WorkerPool& instance() {
    static WorkerPool pool;
    return pool;
  }

  // Claims the pool for one loop; false when it is in use or not this process's.
  bool acquire() {
    if (getpid() != owner_) return false;
    bool expected = false;
    return inUse_.compare_exchange_strong(expected, true, std::memory_order_acquire);
  }

  // Runs `work` on `helpers` pool threads and the caller, and returns when all are done.
  // Call only between acquire() and its release (which this does).
  void run(unsigned helpers, const std::function<void()>& work) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      while (threads_.size() < helpers) {
        const unsigned id = unsigned(threads_.size());
        threads_.emplace_back([this, id] { serve(id); });
      }
      work_ = &work;
      helpers_ = helpers;
      finished_ = 0;
      ++generation_;
    }
    wake_.notify_all();
    // The helpers use the caller's frame: they must be done before it unwinds.
    std::exception_ptr failure;
    try {
      work();
    } catch (...) {
      failure = std::current_exception();
    }
    {
      std::unique_lock<std::mutex> lock(mutex_);
      done_.wait(lock, [&] { return finished_ == helpers_; });
      work_ = nullptr;
    }
    inUse_.store(false, std::memory_order_release);
    if (failure) std::rethrow_exception(failure);
  }

  ~WorkerPool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (std::thread& t : threads_)
      if (t.joinable()) t.join();
  }

 private:
  WorkerPool() : owner_(getpid()) {}

  void serve(unsigned id) {
    poolSlot = id + 1;
    uint64_t seen = 0;
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      if (id >= helpers_) continue;  // this loop wants fewer threads
      const std::function<void()>* work = work_;
      lock.unlock();
      (*work)();
      lock.lock();
      if (++finished_ == helpers_) done_.notify_one();
    }
  }

  const pid_t owner_;
  std::atomic<bool> inUse_{false};
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::vector<std::thread> threads_;
  const std::function<void()>* work_ = nullptr;
  unsigned helpers_ = 0, finished_ = 0;
  uint64_t generation_ = 0;
  bool stop_ = false;
};

}  // namespace

#ifdef UVP_LOOP_TRACE
namespace {
std::mutex traceMutex;
std::vector<LoopTraceEvent> traceEvents;
double traceNow() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
// A parallelFor's span, recorded when it ends (also when its body throws).
struct LoopSpan {
  const void* caller;
  size_t count;
  double start = traceNow();
  ~LoopSpan() {
    LoopTraceEvent e;
    e.caller = caller, e.count = count, e.start = start, e.end = traceNow();
    std::lock_guard<std::mutex> lock(traceMutex);
    traceEvents.push_back(e);
  }
};
}  // namespace

void traceMark(const char* what) {
  LoopTraceEvent e;
  e.mark = what;
  e.start = e.end = traceNow();
  std::lock_guard<std::mutex> lock(traceMutex);
  traceEvents.push_back(e);
}

std::vector<LoopTraceEvent> takeLoopTrace() {
  std::lock_guard<std::mutex> lock(traceMutex);
  return std::exchange(traceEvents, {});
}

bool loopTraceEnabled() { return true; }
#else
void traceMark(const char*) {}
std::vector<LoopTraceEvent> takeLoopTrace() { return {}; }
bool loopTraceEnabled() { return false; }
#endif

void runBeside(const std::function<void()>& side, const std::function<void()>& main) {
  if (!side) {
    main();
    return;
  }
  std::exception_ptr sideFailure, mainFailure;
  std::thread worker([&] {
    try {
      side();
    } catch (...) {
      sideFailure = std::current_exception();
    }
  });
  try {
    main();
  } catch (...) {
    mainFailure = std::current_exception();
  }
  worker.join();  // side uses the caller's frame
  if (mainFailure) std::rethrow_exception(mainFailure);
  if (sideFailure) std::rethrow_exception(sideFailure);
}

void runOnPool(const std::function<void()>& side, const std::function<void()>& main) {
  WorkerPool& pool = WorkerPool::instance();
  if (!side || !pool.acquire()) {
    runBeside(side, main);
    return;
  }
  // The caller runs main (pool.run runs `work` on it too), the pool's first thread (share 1) side.
  std::exception_ptr sideFailure;
  const std::function<void()> work = [&] {
    if (poolSlot != 1) {
      main();
      return;
    }
    try {
      side();
    } catch (...) {
      sideFailure = std::current_exception();
    }
  };
  pool.run(1, work);  // rethrows what main threw, after side is done
  if (sideFailure) std::rethrow_exception(sideFailure);
}

namespace {
// parallelFor, with `side` (when not null) run once by the thread of share 1 before its share.
void loop(size_t n, int threads, const std::function<void(size_t)>& body, const std::function<void()>* side,
          size_t minChunk) {
  const unsigned t = threadCount(threads);
  minChunk = std::max<size_t>(1, minChunk);
  if (t <= 1 || n < 4 * minChunk) {
    if (side) (*side)();
    for (size_t i = 0; i < n; ++i) body(i);
    return;
  }
  // Dynamic chunks balance uneven query costs; the result per index is unaffected. Bodies that
  // are blocks of work (minChunk 1) are taken one at a time: a chunk of the costliest blocks
  // (callers may order them costliest first) would leave the other threads idle at the end.
  const size_t chunk = minChunk == 1 ? 1 : std::max<size_t>(minChunk, n / (t * 16));
  // Each thread takes chunks from its own contiguous share of the range first, then from the
  // others'. The caller is always share 0 and each pool thread always the same share, so a loop
  // over the same indices as the one before finds most of its data where it was written: on the
  // VM here a cache line written by one core costs the other some 100-120 ns to read, against
  // 6-15 ns for the core that wrote it (pointer chase over 64 KB - 1 MB).
  struct alignas(64) Share {
    std::atomic<size_t> next;
    size_t end;
  };
  std::vector<Share> shares(t);
  for (unsigned k = 0; k < t; ++k) {
    shares[k].next.store(n * k / t, std::memory_order_relaxed);
    shares[k].end = n * (k + 1) / t;
  }
  const auto work = [&](unsigned slot) {
    if (side && slot == 1) (*side)();
    for (unsigned s = 0; s < t; ++s) {
      Share& share = shares[(slot + s) % t];
      for (;;) {
        // Chunks shrink towards minChunk as the share runs out, so the threads finish together.
        const size_t seen = share.next.load(std::memory_order_relaxed);
        if (seen >= share.end) break;
        const size_t take = std::max(minChunk, std::min(chunk, (share.end - seen) / 4));
        const size_t begin = share.next.fetch_add(take);
        if (begin >= share.end) break;
        const size_t end = std::min(share.end, begin + take);
        for (size_t i = begin; i < end; ++i) body(i);
      }
    }
  };
  const std::function<void()> worker = [&] { work(poolSlot < t ? poolSlot : 0); };
  WorkerPool& pool = WorkerPool::instance();
  if (pool.acquire()) {
    pool.run(t - 1, worker);
    return;
  }
  std::vector<std::thread> own;
  for (unsigned k = 1; k < t; ++k) own.emplace_back(work, k);
  work(0);
  for (auto& th : own) th.join();
}
}  // namespace

void parallelFor(size_t n, int threads, const std::function<void(size_t)>& body, size_t minChunk) {
#ifdef UVP_LOOP_TRACE
  const LoopSpan span{__builtin_return_address(0), n};
#endif
  loop(n, threads, body, nullptr, minChunk);
}

void parallelForBeside(size_t n, int threads, const std::function<void(size_t)>& body, const std::function<void()>& side,
                       size_t minChunk) {
#ifdef UVP_LOOP_TRACE
  const LoopSpan span{__builtin_return_address(0), n};
#endif
  loop(n, threads, body, &side, minChunk);
}

}  // namespace detail
}  // namespace uvp
