// Lock-free primitives of the control path, and the real-time class of its threads.
#include <gtest/gtest.h>

#include <thread>

#include "alloc_counter.h"
#include "rt/latency_histogram.h"
#include "rt/seqlock.h"
#include "rt/spsc_ring.h"
#include "rt/thread.h"

using namespace segway::rt;

namespace {
struct Pair {
  std::uint64_t a, b;  // always equal when written: a torn read would show a != b
};
}  // namespace

TEST(SeqLock, ReaderNeverSeesATornValue) {
  SeqLock<Pair> slot;
  Pair p{};
  EXPECT_EQ(slot.load(p), 0u);
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= 200000; ++i) slot.store(Pair{i, i});
    done = true;
  });
  std::uint64_t torn = 0, reads = 0;
  while (!done) {
    slot.load(p);
    torn += p.a != p.b;
    ++reads;
  }
  writer.join();
  EXPECT_EQ(torn, 0u) << "of " << reads << " reads";
  EXPECT_EQ(slot.load(p), 200000u);
  EXPECT_EQ(p.a, 200000u);
}

TEST(SpscRing, DropsAndCountsWhenFullAndKeepsOrder) {
  SpscRing<int> ring(4);
  for (int i = 0; i < 6; ++i) ring.push(i);
  EXPECT_EQ(ring.dropped(), 2u);
  int v = -1;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(ring.pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(ring.pop(v));
}

TEST(SpscRing, PushAndHistogramAllocateNothing) {
  SpscRing<double> ring(1024);
  LatencyHistogram h(1000);
  segway::test::AllocationCounter c;
  for (int i = 0; i < 2000; ++i) {
    ring.push(i);
    h.record(i * 1000LL);
  }
  EXPECT_EQ(c.count(), 0u);
}

TEST(LatencyHistogram, Quantiles) {
  LatencyHistogram h(1000);
  EXPECT_TRUE(std::isnan(h.quantile_us(0.5)));
  for (int us = 1; us <= 100; ++us) h.record(us * 1000LL - 500);  // 0.5, 1.5, ... 99.5 µs
  EXPECT_EQ(h.count(), 100u);
  EXPECT_NEAR(h.quantile_us(0.5), 50.0, 1.0);
  EXPECT_NEAR(h.quantile_us(0.99), 99.0, 1.0);
  EXPECT_NEAR(h.max_us(), 99.5, 1e-9);
  h.record(5000000);  // beyond the last bucket: max still exact
  EXPECT_NEAR(h.max_us(), 5000.0, 1e-9);
}


namespace {
/// Runs `body` on a new thread made SCHED_FIFO `priority` first; false when that is not permitted.
template <class Body>
bool on_fifo_thread(int priority, Body body) {
  bool permitted = false;
  std::thread t([&] {
    sched_param sp{};
    sp.sched_priority = priority;
    permitted = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
    if (permitted) body();
  });
  t.join();
  return permitted;
}

/// The scheduling of a thread started from the calling one (what it inherits).
ThreadSched of_a_new_thread() {
  ThreadSched t;
  std::thread([&] { t = this_thread_sched(); }).join();
  return t;
}
}  // namespace

TEST(HousekeepingScope, ThreadsCreatedInsideInheritNormalSchedulingAndTheCallerGetsItsClassBack) {
  ThreadSched inside, after, child_inside, child_after;
  int priority = -1;
  const bool ran = on_fifo_thread(3, [&] {
    {
      HousekeepingScope scope(true);
      priority = scope.fifo_priority();
      inside = this_thread_sched();
      child_inside = of_a_new_thread();  // as Fast DDS's threads, created inside
    }
    after = this_thread_sched();
    child_after = of_a_new_thread();
  });
  if (!ran) GTEST_SKIP() << "SCHED_FIFO not permitted here (needs CAP_SYS_NICE)";
  EXPECT_EQ(priority, 3) << "the priority the delivering threads take back";
  EXPECT_EQ(inside.policy, SCHED_OTHER);
  EXPECT_EQ(child_inside.policy, SCHED_OTHER) << "a thread created inside inherits normal scheduling";
  EXPECT_EQ(after.policy, SCHED_FIFO);
  EXPECT_EQ(after.priority, 3);
  EXPECT_EQ(child_after.policy, SCHED_FIFO) << "threads created after inherit the class again";
  EXPECT_EQ(child_after.priority, 3);
}

TEST(HousekeepingScope, OffItChangesNothing) {
  ThreadSched inside, child;
  int priority = -1;
  const bool ran = on_fifo_thread(3, [&] {
    HousekeepingScope scope(false);
    priority = scope.fifo_priority();
    inside = this_thread_sched();
    child = of_a_new_thread();
  });
  if (!ran) GTEST_SKIP() << "SCHED_FIFO not permitted here (needs CAP_SYS_NICE)";
  EXPECT_EQ(inside.policy, SCHED_FIFO);
  EXPECT_EQ(child.policy, SCHED_FIFO) << "Fast DDS's threads keep the process's class (the default)";
  EXPECT_EQ(priority, 0) << "the delivering threads keep what they inherited";
}

TEST(HousekeepingScope, OnANormalThreadItChangesNothing) {
  ThreadSched before, inside;
  int priority = -1;
  std::thread([&] {
    before = this_thread_sched();
    HousekeepingScope scope(true);
    priority = scope.fifo_priority();
    inside = this_thread_sched();
  }).join();
  ASSERT_EQ(before.policy, SCHED_OTHER);
  EXPECT_EQ(inside.policy, SCHED_OTHER);
  EXPECT_EQ(priority, 0) << "nothing to take back: delivering threads keep what they were created with";
}

TEST(FifoAdoption, TheDeliveringThreadTakesTheClassOnItsFirstSampleWithoutAllocating) {
  FifoAdoption adoption;
  adoption.set({4, -1, false});
  ThreadSched first, later;
  int tid = 0;
  std::size_t allocations = 1;
  std::thread([&] {
    tid = static_cast<int>(::gettid());
    segway::test::AllocationCounter c;
    adoption.on_this_thread();
    first = this_thread_sched();
    adoption.on_this_thread();  // every later sample: nothing to do
    later = this_thread_sched();
    allocations = c.count();
  }).join();
  if (adoption.failures() & kFifoFailed) GTEST_SKIP() << "SCHED_FIFO not permitted here (needs CAP_SYS_NICE)";
  EXPECT_EQ(adoption.tid(), tid);
  EXPECT_EQ(first.policy, SCHED_FIFO);
  EXPECT_EQ(first.priority, 4);
  EXPECT_EQ(later.priority, 4);
  EXPECT_EQ(allocations, 0u);
}
