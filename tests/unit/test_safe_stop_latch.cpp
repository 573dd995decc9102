// The plant's SAFE_STOP latch, apart from DDS: the epoch and reset rules of idl/README.md.
#include <gtest/gtest.h>

#include "safe_stop_latch.h"

using segway::plant::LatchChange;
using segway::plant::SafeStopLatch;

TEST(SafeStopLatch, LatchesOnceAndOnlyAHigherResetOfTheSameEpochClearsIt) {
  SafeStopLatch l;
  EXPECT_FALSE(l.latched());
  EXPECT_EQ(l.offer(false, 7, 0), LatchChange::kNone);
  EXPECT_EQ(l.offer(true, 7, 2), LatchChange::kLatched);
  EXPECT_TRUE(l.latched());
  EXPECT_EQ(l.offer(true, 7, 2), LatchChange::kNone) << "a repeated SAFE_STOP is not a new latch";
  EXPECT_EQ(l.offer(false, 7, 2), LatchChange::kNone) << "RUN without a reset clears nothing";
  EXPECT_TRUE(l.latched());
  EXPECT_EQ(l.offer(true, 7, 3), LatchChange::kNone) << "a reset while still SAFE_STOP clears nothing";
  EXPECT_EQ(l.offer(false, 7, 3), LatchChange::kCleared);
  EXPECT_FALSE(l.latched());
  EXPECT_EQ(l.latches(), 1u);
}

TEST(SafeStopLatch, ARestartedSupervisorClearsOnlyWithAResetOfItsOwn) {
  SafeStopLatch l;
  ASSERT_EQ(l.offer(true, 7, 5), LatchChange::kLatched);
  EXPECT_EQ(l.offer(false, 9, 0), LatchChange::kNone) << "a new epoch alone is no reset";
  EXPECT_TRUE(l.latched());
  EXPECT_EQ(l.offer(true, 9, 0), LatchChange::kNone);
  EXPECT_EQ(l.offer(false, 9, 1), LatchChange::kCleared) << "any reset of the new epoch";
  EXPECT_FALSE(l.latched());
  // Latched again by the new epoch: its counter from then on decides.
  ASSERT_EQ(l.offer(true, 9, 1), LatchChange::kLatched);
  EXPECT_EQ(l.offer(false, 9, 1), LatchChange::kNone);
  EXPECT_EQ(l.offer(false, 9, 2), LatchChange::kCleared);
  EXPECT_EQ(l.latches(), 2u);
}
