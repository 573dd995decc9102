#pragma once
/// @file
/// The studies' thread pool: indices handed out one at a time, in order, to the caller's
/// thread and threads − 1 others (never more threads than indices), each with a state of its
/// own (a Simulator). Results written per index stay deterministic.

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

namespace segway {

struct NoProgress {
  void operator()(int, bool) const {}
};

/// Runs body(index, state) for every index in [0, total), state = make_state() once per
/// thread; after each index, after(done, on_caller): done the indices finished so far, on_caller
/// whether this is the caller's thread.
template <class MakeState, class Body, class After = NoProgress>
void parallel_for(int total, int threads, MakeState&& make_state, Body&& body, After&& after = {}) {
  std::atomic<int> next{0}, done{0};
  auto worker = [&](bool on_caller) {
    auto state = make_state();
    for (int i = next++; i < total; i = next++) {
      body(i, state);
      after(++done, on_caller);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min(std::max(1, threads), total); ++t) pool.emplace_back(worker, false);
  worker(true);
  for (auto& th : pool) th.join();
}

}  // namespace segway
