// Lock-free primitives of the control path.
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

