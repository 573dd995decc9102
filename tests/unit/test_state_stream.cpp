// The state stream's checks (common/loop/state_stream.h), without DDS: what the controller
// and the supervisor refuse and count, decided in one place.
#include <gtest/gtest.h>

#include "alloc_counter.h"
#include "loop/state_stream.h"

namespace segway::loop {
namespace {

StateHeader at(std::uint64_t epoch, std::uint64_t seq) { return {epoch, seq, true, false}; }

TEST(StateStream, TheFirstStateIsANewEpochNotARestartAndInOrderStatesAreAccepted) {
  StateStreamFilter f;
  EXPECT_FALSE(f.any());
  StreamStep s = f.check(at(7, 5));
  EXPECT_EQ(s.verdict, StateVerdict::kAccept);
  EXPECT_TRUE(s.new_epoch);
  EXPECT_FALSE(s.restart);
  EXPECT_EQ(s.skipped, 0u) << "nothing is missing before the first state seen";
  s = f.check(at(7, 6));
  EXPECT_EQ(s.verdict, StateVerdict::kAccept);
  EXPECT_FALSE(s.new_epoch);
  EXPECT_EQ(s.skipped, 0u);
  EXPECT_EQ(f.last_seq(), 6u);
  EXPECT_EQ(f.epoch(), 7u);
}

TEST(StateStream, AGapCountsTheStatesSkippedAndARepeatedSeqIsNotBackwards) {
  StateStreamFilter f;
  f.check(at(1, 10));
  EXPECT_EQ(f.check(at(1, 14)).skipped, 3u);
  const StreamStep again = f.check(at(1, 14));  // the plant repeats its last word
  EXPECT_EQ(again.verdict, StateVerdict::kAccept);
  EXPECT_EQ(again.skipped, 0u);
}

TEST(StateStream, AnOlderStateWithinAnEpochIsBackwardsAndLeavesTheOrderAsItWas) {
  StateStreamFilter f;
  f.check(at(1, 10));
  const StreamStep back = f.check(at(1, 9));
  EXPECT_EQ(back.verdict, StateVerdict::kBackwards);
  EXPECT_EQ(f.last_seq(), 10u);
  EXPECT_EQ(f.check(at(1, 11)).skipped, 0u) << "the order is still 10";
}

TEST(StateStream, ARestartedPlantsSeqZeroIsARestartNotAnOldState) {
  StateStreamFilter f;
  f.check(at(1, 5000));
  const StreamStep s = f.check(at(2, 0));
  EXPECT_EQ(s.verdict, StateVerdict::kAccept);
  EXPECT_TRUE(s.new_epoch);
  EXPECT_TRUE(s.restart);
  EXPECT_EQ(s.skipped, 0u) << "no gap across epochs";
  EXPECT_EQ(f.epoch(), 2u);
  // And an old epoch's late state is a new epoch again, not a backwards one of this run.
  const StreamStep late = f.check(at(1, 5001));
  EXPECT_TRUE(late.restart);
  EXPECT_EQ(late.verdict, StateVerdict::kAccept);
}

TEST(StateStream, ANonFiniteStateIsRefusedButTakesItsPlaceInTheOrder) {
  StateStreamFilter f;
  f.check(at(1, 1));
  EXPECT_EQ(f.check({1, 2, false, false}).verdict, StateVerdict::kNonFinite);
  EXPECT_EQ(f.check(at(1, 1)).verdict, StateVerdict::kBackwards) << "older than the refused one";
  EXPECT_EQ(f.check(at(1, 3)).skipped, 0u);
  // Non-finite wins over the fault flag: there is no state to read the flag of.
  EXPECT_EQ(f.check({1, 4, false, true}).verdict, StateVerdict::kNonFinite);
}

TEST(StateStream, TheBackendFaultFlagIsItsOwnVerdictInOrder) {
  StateStreamFilter f;
  f.check(at(3, 1));
  EXPECT_EQ(f.check({3, 2, true, true}).verdict, StateVerdict::kBackendFault);
  EXPECT_EQ(f.check({3, 1, true, true}).verdict, StateVerdict::kBackwards) << "order first";
  EXPECT_EQ(f.last_seq(), 2u);
}

TEST(StateStream, ChecksAllocateNothing) {
  StateStreamFilter f;
  test::AllocationCounter counter;
  for (std::uint64_t i = 0; i < 1000; ++i) f.check({i / 100, i % 100 == 50 ? i - 3 : i, i % 7 != 0, i % 11 == 0});
  EXPECT_EQ(counter.count(), 0u);
}

}  // namespace
}  // namespace segway::loop
