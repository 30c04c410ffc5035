// parallelFor: every index exactly once, whatever the count, thread count and chunk size (the
// transfer's results depend on it, its determinism too: no index may be skipped or repeated).
#include <doctest/doctest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "transfer_internal.h"

using uvp::detail::parallelFor;

TEST_CASE("parallel: runBeside runs both, side on another thread, and rethrows after both are done") {
  std::atomic<bool> sideRan{false};
  std::thread::id sideThread, mainThread;
  uvp::detail::runBeside([&] { sideThread = std::this_thread::get_id(); sideRan = true; },
                         [&] { mainThread = std::this_thread::get_id(); });
  CHECK(sideRan);
  CHECK(bool(mainThread == std::this_thread::get_id()));
  CHECK(bool(sideThread != mainThread));
  // An exception from either side comes back only once the other side has finished.
  std::atomic<bool> mainDone{false};
  CHECK_THROWS_AS(uvp::detail::runBeside([] { throw std::runtime_error("side"); },
                                         [&] { std::this_thread::sleep_for(std::chrono::milliseconds(20)); mainDone = true; }),
                  std::runtime_error);
  CHECK(mainDone);
  std::atomic<bool> sideDone{false};
  CHECK_THROWS_AS(uvp::detail::runBeside([&] { std::this_thread::sleep_for(std::chrono::milliseconds(20)); sideDone = true; },
                                         [] { throw std::logic_error("main"); }),
                  std::logic_error);
  CHECK(sideDone);
  bool alone = false;
  uvp::detail::runBeside({}, [&] { alone = true; });
  CHECK(alone);
}

TEST_CASE("parallel: runOnPool runs side on the pool's kept thread when it is free, on one of its own when not") {
  auto sideThreadOf = [](std::thread::id& main) {
    std::thread::id side;
    uvp::detail::runOnPool([&] { side = std::this_thread::get_id(); }, [&] { main = std::this_thread::get_id(); });
    return side;
  };
  // The pool's thread, alive between loops (so no new thread can have its id): the one of a
  // 2-thread loop that is not the caller. Each block waits for the other's start, so both run.
  std::thread::id poolThread;
  {
    std::atomic<int> started{0};
    std::mutex m;
    const std::thread::id caller = std::this_thread::get_id();
    parallelFor(8, 2, [&](size_t i) {
      if (i % 4 == 0) {  // the first index of each thread's share
        started.fetch_add(1);
        const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
        while (started.load() < 2 && std::chrono::steady_clock::now() < until) std::this_thread::yield();
      }
      std::lock_guard<std::mutex> lock(m);
      if (std::this_thread::get_id() != caller) poolThread = std::this_thread::get_id();
    }, 1);
  }
  REQUIRE(bool(poolThread != std::thread::id()));
  std::thread::id main1, main2;
  const std::thread::id first = sideThreadOf(main1), second = sideThreadOf(main2);
  CHECK(bool(main1 == std::this_thread::get_id()));
  CHECK(bool(first == poolThread));  // the kept thread, not a new one
  CHECK(bool(second == poolThread));
  // Inside a loop on the pool (the pool in use): still two threads, the side on a new one.
  std::atomic<int> ran{0}, apart{0};
  parallelFor(8, 2, [&](size_t) {
    std::thread::id m;
    const std::thread::id s = sideThreadOf(m);
    ran.fetch_add(1);
    if (s != m && s != first) apart.fetch_add(1);
  }, 1);
  CHECK(ran.load() == 8);
  CHECK(apart.load() == 8);
  // Exceptions come back once both are done, from either side; the pool stays usable.
  std::atomic<bool> mainDone{false}, sideDone{false};
  CHECK_THROWS_AS(uvp::detail::runOnPool([] { throw std::runtime_error("side"); },
                                         [&] { std::this_thread::sleep_for(std::chrono::milliseconds(20)); mainDone = true; }),
                  std::runtime_error);
  CHECK(mainDone);
  CHECK_THROWS_AS(uvp::detail::runOnPool([&] { std::this_thread::sleep_for(std::chrono::milliseconds(20)); sideDone = true; },
                                         [] { throw std::logic_error("main"); }),
                  std::logic_error);
  CHECK(sideDone);
  std::thread::id main3;
  CHECK(bool(sideThreadOf(main3) == first));
}

TEST_CASE("parallel: parallelFor visits every index exactly once for any count, thread count and chunk") {
  for (size_t n : {0, 1, 3, 4, 63, 64, 255, 256, 257, 1000, 4097, 100003}) {
    for (int threads : {1, 2, 3, 8}) {
      for (size_t minChunk : {1, 4, 16, 64}) {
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

TEST_CASE("parallel: each thread starts on its own share of the range, then takes from the others'") {
  // 4 blocks on 2 threads: shares [0, 2) and [2, 4). Block 0 waits until block 2 has started,
  // block 1 until block 0 is done. With one shared counter (the schedule before shares) the
  // second thread took block 1 and waited for block 0, which waited for block 2 that nobody
  // started: both timed out. With shares the second thread starts at block 2. Each wait is
  // bounded, so a failure cannot hang the suite.
  for (int round = 0; round < 20; ++round) {
    std::atomic<bool> started2{false}, done0{false}, timedOut{false};
    auto waitFor = [&](const std::atomic<bool>& flag) {
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
      while (!flag.load()) {
        if (std::chrono::steady_clock::now() > give_up) { timedOut = true; return; }
        std::this_thread::yield();
      }
    };
    std::atomic<int> visits[4] = {{0}, {0}, {0}, {0}};
    parallelFor(4, 2, [&](size_t i) {
      visits[i].fetch_add(1);
      if (i == 2) started2 = true;
      if (i == 0) {
        waitFor(started2);
        done0 = true;
      }
      if (i == 1) waitFor(done0);
    }, 1);
    INFO("round " << round);
    CHECK_FALSE(timedOut.load());
    for (auto& v : visits) CHECK(v.load() == 1);
    if (timedOut.load()) break;  // (one failure shows it; each costs a wait)
  }
}

TEST_CASE("parallel: parallelForBeside runs its side task once, on another thread while the caller loops") {
  for (size_t n : {0, 1, 3, 255, 256, 4097}) {
    for (int threads : {1, 2, 3}) {
      std::vector<std::atomic<int>> visits(n);
      for (auto& v : visits) v = 0;
      std::atomic<int> sides{0};
      std::thread::id sideThread;
      uvp::detail::parallelForBeside(n, threads, [&](size_t i) { visits[i].fetch_add(1); }, [&] {
        sides.fetch_add(1);
        sideThread = std::this_thread::get_id();
      }, 64);
      size_t wrong = 0;
      for (auto& v : visits) wrong += v.load() != 1;
      INFO("n " << n << ", threads " << threads);
      CHECK(wrong == 0);
      CHECK(sides.load() == 1);
      // Parallel loops (2+ threads, 4 chunks' worth of indices) run it on another thread.
      CHECK((sideThread != std::this_thread::get_id()) == (threads >= 2 && n >= 256));
    }
  }
  // The caller's first index waits (bounded) for the side task to start: it runs beside the loop.
  std::atomic<bool> sideStarted{false}, timedOut{false};
  const std::thread::id me = std::this_thread::get_id();
  uvp::detail::parallelForBeside(1024, 2, [&](size_t) {
    if (std::this_thread::get_id() != me) return;
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (!sideStarted.load()) {
      if (std::chrono::steady_clock::now() > give_up) { timedOut = true; return; }
      std::this_thread::yield();
    }
  }, [&] { sideStarted = true; }, 16);
  CHECK_FALSE(timedOut.load());
}

TEST_CASE("parallel: loops inside loops, loops from two threads at once, and a throwing body") {
  // The kept threads serve one loop at a time; a loop that finds them busy starts threads of its
  // own. Each case must still visit every index exactly once, and nothing may hang (each wait is
  // bounded by the loops finishing).
  constexpr size_t outer = 64, inner = 512;
  std::vector<std::atomic<int>> visits(outer * inner);
  for (auto& v : visits) v = 0;
  parallelFor(outer, 2, [&](size_t i) {
    parallelFor(inner, 2, [&](size_t j) { visits[i * inner + j].fetch_add(1); }, 16);
  }, 1);
  size_t wrong = 0;
  for (auto& v : visits) wrong += v.load() != 1;
  CHECK(wrong == 0);

  // Two callers at once, many loops each, varying thread counts (the pool grows to 7 helpers).
  std::vector<std::atomic<long>> sums(2);
  for (auto& s : sums) s = 0;
  auto caller = [&](int who) {
    for (int round = 0; round < 200; ++round)
      parallelFor(1000, 2 + (round % 7), [&](size_t k) { sums[size_t(who)].fetch_add(long(k)); }, 16);
  };
  std::thread other(caller, 1);
  caller(0);
  other.join();
  CHECK(sums[0].load() == 200L * 999 * 1000 / 2);
  CHECK(sums[1].load() == 200L * 999 * 1000 / 2);

  // A body that throws on the calling thread: the exception reaches the caller once the other
  // threads are done with the loop, and the next loop runs normally. The other thread waits
  // (bounded) until the caller has run a body, so the caller surely gets one.
  std::atomic<bool> callerStarted{false}, timedOut{false};
  std::atomic<size_t> helped{0};
  const std::thread::id me = std::this_thread::get_id();
  CHECK_THROWS_AS(parallelFor(4096, 2, [&](size_t) {
    if (std::this_thread::get_id() == me) {
      if (!callerStarted.exchange(true)) throw std::runtime_error("body failed");
      return;
    }
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (!callerStarted.load()) {
      if (std::chrono::steady_clock::now() > give_up) { timedOut = true; break; }
      std::this_thread::yield();
    }
    helped.fetch_add(1);
  }, 16), std::runtime_error);
  CHECK_FALSE(timedOut.load());
  CHECK(helped.load() > 0);
  std::atomic<size_t> after{0};
  parallelFor(4096, 2, [&](size_t) { after.fetch_add(1); }, 16);
  CHECK(after.load() == 4096);
}

TEST_CASE("parallel: the loop trace records each loop and mark only in a UVP_LOOP_TRACE build") {
  uvp::detail::takeLoopTrace();  // whatever earlier tests left
  std::atomic<size_t> ran{0};
  uvp::detail::parallelFor(1000, 2, [&](size_t) { ++ran; });
  uvp::detail::traceMark("after the loop");
  const std::vector<uvp::detail::LoopTraceEvent> events = uvp::detail::takeLoopTrace();
  CHECK(ran == 1000);
  if (uvp::detail::loopTraceEnabled()) {
    REQUIRE(events.size() == 2);
    CHECK(events[0].mark == nullptr);
    CHECK(events[0].caller != nullptr);
    CHECK(events[0].count == 1000);
    CHECK(events[0].end >= events[0].start);
    REQUIRE(events[1].mark != nullptr);
    CHECK(std::string(events[1].mark) == "after the loop");
    CHECK(events[1].start >= events[0].end);
    CHECK(uvp::detail::takeLoopTrace().empty());  // taken: cleared
  } else {
    CHECK(events.empty());  // the default build records nothing
  }
}
