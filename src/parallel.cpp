// A minimal parallel-for over independent indices (std::thread; no work stealing needed since
// per-index costs are similar). Contiguous chunks keep each thread's writes on its own cache lines.
#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

#include "transfer_internal.h"

namespace uvp {
namespace detail {

unsigned threadCount(int threads) {
  return threads > 0 ? unsigned(threads) : std::max(1u, std::thread::hardware_concurrency());
}

void parallelFor(size_t n, int threads, const std::function<void(size_t)>& body, size_t minChunk) {
  const unsigned t = threadCount(threads);
  minChunk = std::max<size_t>(1, minChunk);
  if (t <= 1 || n < 4 * minChunk) {
    for (size_t i = 0; i < n; ++i) body(i);
    return;
  }
  // Dynamic chunks balance uneven query costs; the result per index is unaffected. Bodies that
  // are blocks of work (minChunk 1) are taken one at a time: a chunk of the costliest blocks
  // (callers may order them costliest first) would leave the other threads idle at the end.
  const size_t chunk = minChunk == 1 ? 1 : std::max<size_t>(minChunk, n / (t * 16));
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (;;) {
      size_t begin = next.fetch_add(chunk);
      if (begin >= n) return;
      size_t end = std::min(n, begin + chunk);
      for (size_t i = begin; i < end; ++i) body(i);
    }
  };
  std::vector<std::thread> pool;
  for (unsigned k = 1; k < t; ++k) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
}

}  // namespace detail
}  // namespace uvp
