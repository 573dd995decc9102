// Lock-free primitives of the control path, and the real-time class of its threads.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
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

namespace {
int nice_of(pid_t tid) {
  errno = 0;
  const int n = ::getpriority(PRIO_PROCESS, static_cast<id_t>(tid));
  return errno == 0 ? n : 999;
}
int priority_of(pid_t tid) {
  sched_param sp{};
  return sched_getparam(tid, &sp) == 0 ? sp.sched_priority : -1;
}
}  // namespace

TEST(DeferredRealtime, StartUpAtNiceMinus20ThenEveryThreadOfItBackButThoseThatChoseTheirOwn) {
  // In a child process: resume() sets every thread of the process, and the deferral is the
  // process's.
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::setpriority(PRIO_PROCESS, 0, 2);  // a nice of its own before, to be given back
    sched_param sp{};
    sp.sched_priority = 7;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) _exit(77);  // not permitted here
    const pid_t main_tid = ::gettid();
    DeferredRealtime start_up;
    if (DeferredRealtime::active_priority() != 7) _exit(10);
    if (sched_getscheduler(0) != SCHED_OTHER || nice_of(main_tid) != kStartUpNice) _exit(11);
    std::atomic<pid_t> made{0}, own{0}, writer{0};
    std::atomic<bool> done{false};
    auto wait_done = [&] { while (!done) std::this_thread::sleep_for(std::chrono::milliseconds(1)); };
    std::thread t_made([&] { made = ::gettid(); wait_done(); });  // a DDS receive thread
    std::thread t_own([&] {  // a loop thread that sets its own priority
      sched_param p9{};
      p9.sched_priority = 9;
      pthread_setschedparam(pthread_self(), SCHED_FIFO, &p9);
      own = ::gettid();
      wait_done();
    });
    std::thread t_writer([&] {  // a file writer (logging's)
      leave_real_time();
      writer = ::gettid();
      wait_done();
    });
    while (!made || !own || !writer) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    int code = 0;
    if (sched_getscheduler(made) != SCHED_OTHER || nice_of(made) != kStartUpNice) code = 12;
    else if (sched_getscheduler(writer) != SCHED_OTHER || nice_of(writer) != 2) code = 13;
    else if (start_up.resume() != 0) code = 14;
    else if (sched_getscheduler(main_tid) != SCHED_FIFO || priority_of(main_tid) != 7 || nice_of(main_tid) != 2) code = 15;
    else if (sched_getscheduler(made) != SCHED_FIFO || priority_of(made) != 7 || nice_of(made) != 2) code = 16;
    else if (sched_getscheduler(own) != SCHED_FIFO || priority_of(own) != 9) code = 17;
    else if (sched_getscheduler(writer) != SCHED_OTHER || nice_of(writer) != 2) code = 18;
    else if (DeferredRealtime::active_priority() != 0 || start_up.resume() != 0) code = 19;
    done = true;
    t_made.join();
    t_own.join();
    t_writer.join();
    _exit(code);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  if (WEXITSTATUS(status) == 77) GTEST_SKIP() << "SCHED_FIFO not permitted here";
  EXPECT_EQ(WEXITSTATUS(status), 0)
      << "10 no deferral, 11 the start-up not at SCHED_OTHER nice -20, 12 a thread made meanwhile not so, 13 a writer "
         "that left the class not at the nice from before, 14 resume failed, 15 the main thread, 16 the thread made "
         "meanwhile not back at FIFO 7 nice 2, 17 the thread with its own priority changed, 18 the writer put back "
         "into the class, 19 a second resume did something";
}

TEST(DeferredRealtime, OnANormalThreadNothingIsDeferred) {
  const ThreadSched before = this_thread_sched();
  const int nice_before = nice_of(::gettid());
  int active = -1;
  ThreadSched inside;
  int nice_inside = 0;
  std::thread([&] {
    DeferredRealtime start_up;
    active = DeferredRealtime::active_priority();
    inside = this_thread_sched();
    nice_inside = nice_of(::gettid());
  }).join();
  EXPECT_EQ(active, 0);
  EXPECT_EQ(inside.policy, before.policy);
  EXPECT_EQ(nice_inside, nice_before);
}
