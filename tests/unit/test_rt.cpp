// Lock-free primitives of the control path.
#include <sys/syscall.h>
#include <sys/wait.h>
#include <pthread.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "service/deferred_realtime.h"
#include <gtest/gtest.h>

#include <thread>

#include "alloc_counter.h"
#include "rt/latency_histogram.h"
#include "rt/seqlock.h"
#include "rt/spsc_ring.h"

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

TEST(DeferredRealtime, StartUpRunsAtNormalPriorityAndResumeReturnsEveryThreadButOneThatSetItsOwn) {
  // In a child process: resume() touches every thread of the process.
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    sched_param sp{};
    sp.sched_priority = 7;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) _exit(77);  // not permitted here
    segway::service::DeferredRealtime rt;
    if (!rt.deferred() || rt.priority() != 7) _exit(10);
    if (sched_getscheduler(0) != SCHED_OTHER) _exit(11);  // start-up at normal priority
    std::atomic<int> inherited_tid{0}, own_tid{0};
    std::atomic<bool> done{false};
    std::thread inherited([&] {  // a thread start-up makes (a DDS receive thread): SCHED_OTHER
      inherited_tid = static_cast<int>(syscall(SYS_gettid));
      while (!done) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    });
    std::thread own([&] {  // a loop thread that sets its own priority
      sched_param p9{};
      p9.sched_priority = 9;
      pthread_setschedparam(pthread_self(), SCHED_FIFO, &p9);
      own_tid = static_cast<int>(syscall(SYS_gettid));
      while (!done) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    });
    while (!inherited_tid || !own_tid) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (sched_getscheduler(inherited_tid) != SCHED_OTHER) _exit(12);
    const int failed = rt.resume();
    sched_param got{};
    int code = 0;
    if (failed != 0) code = 13;
    else if (sched_getscheduler(0) != SCHED_FIFO || (sched_getparam(0, &got), got.sched_priority) != 7) code = 14;
    else if (sched_getscheduler(inherited_tid) != SCHED_FIFO || (sched_getparam(inherited_tid, &got), got.sched_priority) != 7) code = 15;
    else if (sched_getscheduler(own_tid) != SCHED_FIFO || (sched_getparam(own_tid, &got), got.sched_priority) != 9) code = 16;
    done = true;
    inherited.join();
    own.join();
    _exit(code);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  if (WEXITSTATUS(status) == 77) GTEST_SKIP() << "SCHED_FIFO not permitted here";
  EXPECT_EQ(WEXITSTATUS(status), 0) << "10 not deferred, 11 start-up still real-time, 12 a new thread not at normal "
                                       "priority, 13 resume failed, 14 the main thread, 15 the new thread, 16 the "
                                       "thread with its own priority";
}
