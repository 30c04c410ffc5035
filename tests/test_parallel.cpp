// parallelFor: every index exactly once, whatever the count, thread count and chunk size (the
// transfer's results depend on it, its determinism too: no index may be skipped or repeated).
#include <doctest/doctest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <memory>
#include <vector>

#include "transfer_internal.h"

using uvp::detail::parallelFor;

TEST_CASE("parallel: parallelFor visits every index exactly once for any count, thread count and chunk") {
  for (size_t n : {0, 1, 3, 4, 63, 64, 255, 256, 257, 1000, 4097}) {
    for (int threads : {1, 2, 3, 8}) {
      for (size_t minChunk : {1, 16, 64}) {
        std::unique_ptr<std::atomic<int>[]> visits(new std::atomic<int>[n + 1]);
        for (size_t i = 0; i <= n; ++i) visits[i] = 0;
        parallelFor(n, threads, [&](size_t i) { visits[i].fetch_add(1); }, minChunk);
        size_t wrong = 0;
        for (size_t i = 0; i < n; ++i) wrong += visits[i].load() != 1;
        INFO("n " << n << ", threads " << threads << ", minChunk " << minChunk);
        CHECK(wrong == 0);
        CHECK(visits[n].load() == 0);  // nothing past the end
      }
    }
  }
}

TEST_CASE("parallel: blocks of work (minChunk 1) are taken one at a time, so two costly ones go to two threads") {
  // 64 blocks on 2 threads, the first two of which each wait until both have started. Handed
  // out in chunks (64 / 32 = 2 at a time, as for fine-grained bodies), one thread would take both
  // and the first would wait in vain; the wait is bounded, so a failure cannot hang the suite.
  std::atomic<int> started{0};
  std::atomic<bool> timedOut{false};
  parallelFor(64, 2, [&](size_t i) {
    if (i >= 2) return;
    started.fetch_add(1);
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (started.load() < 2) {
      if (std::chrono::steady_clock::now() > give_up) { timedOut = true; return; }
      std::this_thread::yield();
    }
  }, 1);
  CHECK(started.load() == 2);
  CHECK_FALSE(timedOut.load());
}
