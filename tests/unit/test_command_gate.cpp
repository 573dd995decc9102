// The plant's command rules and the hot-standby arbitration, without DDS.
#include <gtest/gtest.h>

#include <cmath>

#include "command_gate.h"

using namespace segway::plant;

namespace {
constexpr std::int64_t kMs = 1000000;

struct Rig {
  PublishedStates states;
  CommandGate gate;
  std::uint64_t seq = 0;
  std::int64_t now = 1000 * kMs;
  explicit Rig(GateConfig cfg) : gate(cfg, states) { publish(); }
  static std::int64_t stamp(std::uint64_t s) { return 1000 * kMs + static_cast<std::int64_t>(s) * kMs; }
  void publish() { states.published(seq, stamp(seq)); }
  void next() {
    ++seq;
    now = stamp(seq);
    publish();
  }
  Verdict answer(std::uint32_t id, double u = 1.0, std::int64_t delay = 100000, ControllerSwitch* sw = nullptr) {
    return answer_state(id, seq, u, delay, sw);
  }
  Verdict answer_state(std::uint32_t id, std::uint64_t s, double u = 1.0, std::int64_t delay = 100000,
                       ControllerSwitch* sw = nullptr) {
    return gate.offer({u, s, stamp(s), id}, now + delay, sw);
  }
};

/// A hot-standby pair (1 the primary, back in command after 5 states in a row), the rest as in `c`.
GateConfig pair(GateConfig c = {}) {
  c.controllers = {1, 2};
  c.failback_states = 5;
  return c;
}
}  // namespace

TEST(CommandGate, EveryRuleInOrderAndEachCounted) {
  Rig r(pair());
  EXPECT_EQ(r.gate.offer({NAN, 0, Rig::stamp(0), 1}, r.now), Verdict::kNonFinite);
  EXPECT_EQ(r.gate.offer({1e4, 0, Rig::stamp(0), 1}, r.now), Verdict::kOutOfRange);
  EXPECT_EQ(r.gate.offer({NAN, 0, Rig::stamp(0), 9}, r.now), Verdict::kNonFinite) << "rule 1 comes first";
  EXPECT_EQ(r.gate.offer({1.0, 0, Rig::stamp(0), 9}, r.now), Verdict::kUnknownController);
  EXPECT_EQ(r.gate.offer({1.0, 7, Rig::stamp(7), 1}, r.now), Verdict::kUnknownState) << "a state not yet published";
  EXPECT_EQ(r.gate.offer({1.0, 0, Rig::stamp(0) + 1, 1}, r.now), Verdict::kUnknownState) << "the wrong stamp";
  EXPECT_EQ(r.gate.offer({1.0, 0, Rig::stamp(0), 1}, r.now + 4 * kMs), Verdict::kStale);
  EXPECT_EQ(r.answer(1), Verdict::kApplied);
  r.next();
  EXPECT_EQ(r.answer(1), Verdict::kApplied);
  EXPECT_EQ(r.answer_state(1, 0), Verdict::kOutOfOrder);
  for (const Verdict v : {Verdict::kOutOfRange, Verdict::kUnknownController, Verdict::kStale, Verdict::kOutOfOrder})
    EXPECT_EQ(r.gate.count(v), 1u) << verdict_name(v);
  for (const Verdict v : {Verdict::kNonFinite, Verdict::kUnknownState, Verdict::kApplied})
    EXPECT_EQ(r.gate.count(v), 2u) << verdict_name(v);
  EXPECT_EQ(r.gate.received(), 10u);
}

TEST(CommandGate, TheStateRingForgetsOldStates) {
  Rig r(pair());
  for (std::size_t i = 0; i < PublishedStates::kRing; ++i) r.next();
  EXPECT_FALSE(r.states.matches(0, Rig::stamp(0)));
  EXPECT_TRUE(r.states.matches(r.seq, Rig::stamp(r.seq)));
}

TEST(CommandGate, PrimaryInCommandBackupStandsByThenTakesOverOnTheSecondMissedState) {
  Rig r(pair());
  for (int k = 0; k < 10; ++k) {
    EXPECT_EQ(r.answer(1, 2.0), Verdict::kApplied);
    EXPECT_EQ(r.answer(2, 2.0, 150000), Verdict::kStandby);
    r.next();
  }
  EXPECT_EQ(r.gate.in_command(), 1u);
  // The primary dies after answering state 9 (the loop is now at 10).
  EXPECT_EQ(r.answer(2, 2.5), Verdict::kStandby) << "one missed state is not a failure";
  r.next();
  ControllerSwitch sw;
  EXPECT_EQ(r.answer(2, 2.6, 150000, &sw), Verdict::kApplied) << "the second missed state is";
  EXPECT_EQ(r.gate.in_command(), 2u);
  EXPECT_EQ(sw.from, 1u);
  EXPECT_EQ(sw.to, 2u);
  EXPECT_EQ(sw.state_seq, 11u);
  EXPECT_EQ(sw.gap_ns, 2 * kMs + 50000) << "from the last primary command to this one";
  EXPECT_DOUBLE_EQ(sw.voltage_before, 2.0);
  EXPECT_DOUBLE_EQ(sw.voltage_after, 2.6);
  EXPECT_EQ(sw.why, SwitchWhy::kFailover);
  EXPECT_EQ(r.gate.switches(), 2u);  // none -> 1 at the start, 1 -> 2
}

TEST(CommandGate, AtStartPriorityDecidesAtOnce) {
  Rig r(pair());
  EXPECT_EQ(r.answer(2), Verdict::kApplied) << "with no one in command, any listed controller is taken";
  ControllerSwitch sw;
  EXPECT_EQ(r.answer(1, 1.0, 150000, &sw), Verdict::kApplied) << "the primary, at start-up, at once";
  EXPECT_EQ(sw.why, SwitchWhy::kPriority);
  r.next();
  EXPECT_EQ(r.answer(2), Verdict::kStandby);
  EXPECT_EQ(r.gate.in_command(), 1u);
}

TEST(CommandGate, TheReturningPrimaryTakesBackOnlyAfterAnUnbrokenStreak) {
  Rig r(pair());
  EXPECT_EQ(r.answer(1), Verdict::kApplied);
  EXPECT_EQ(r.answer(2), Verdict::kStandby);
  r.next();
  EXPECT_EQ(r.answer(2), Verdict::kStandby);  // the primary stalls from here
  r.next();
  EXPECT_EQ(r.answer(2), Verdict::kApplied) << "failover";
  r.next();
  // The primary answers again, but misses one state before its streak reaches failback_states.
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(r.answer(1), Verdict::kStandby);
    EXPECT_EQ(r.answer(2), Verdict::kApplied);
    r.next();
  }
  EXPECT_EQ(r.answer(2), Verdict::kApplied);
  r.next();  // the primary missed this state: its streak starts again
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(r.answer(1), Verdict::kStandby) << k;
    EXPECT_EQ(r.answer(2), Verdict::kApplied);
    r.next();
  }
  ControllerSwitch sw;
  EXPECT_EQ(r.answer(1, 1.0, 100000, &sw), Verdict::kApplied) << "the fifth answer in a row";
  EXPECT_EQ(sw.why, SwitchWhy::kFailback);
  EXPECT_EQ(r.answer(2), Verdict::kStandby);
  EXPECT_EQ(r.gate.switches(), 3u);  // none -> 1, 1 -> 2, 2 -> 1
  const auto by = r.gate.applied_by_controller();
  ASSERT_EQ(by.size(), 2u);
  EXPECT_EQ(by[0].first, 1u);
  EXPECT_EQ(by[0].second, 2u);
  EXPECT_EQ(by[1].second, 10u);
}

TEST(CommandGate, APrimaryThatFailsOverCannotTakeBackWithTheStreakItHadBefore) {
  Rig r(pair());
  for (int k = 0; k < 10; ++k) {  // a long streak, well past failback_states
    EXPECT_EQ(r.answer(1), Verdict::kApplied);
    EXPECT_EQ(r.answer(2), Verdict::kStandby);
    r.next();
  }
  EXPECT_EQ(r.answer(2), Verdict::kStandby);
  r.next();
  EXPECT_EQ(r.answer(2), Verdict::kApplied) << "the primary missed two states: failover";
  // Its late answers arrive in order; they must not count towards taking command back.
  EXPECT_EQ(r.answer_state(1, r.seq - 1), Verdict::kStandby);
  EXPECT_EQ(r.answer(1), Verdict::kStandby);
  r.next();
  EXPECT_EQ(r.answer(2), Verdict::kApplied);
  EXPECT_EQ(r.answer(1), Verdict::kStandby) << "no flapping back after one glitch";
  EXPECT_EQ(r.gate.in_command(), 2u);
}

TEST(CommandGate, WhenTheBackupInCommandStallsTooThePrimaryTakesOverAtOnceWithoutItsStreak) {
  // The soak's finding: the primary failed over to the backup (a glitch), is answering again
  // but has not yet the streak to take command back, and then the backup stalls. The primary
  // must take command at the next state, not after failback_states of stale periods.
  Rig r(pair());
  EXPECT_EQ(r.answer(1), Verdict::kApplied);
  r.next();
  EXPECT_EQ(r.answer(2), Verdict::kStandby);
  r.next();
  EXPECT_EQ(r.answer(2), Verdict::kApplied) << "the primary missed a state: failover";
  EXPECT_EQ(r.answer(1), Verdict::kStandby);
  r.next();
  EXPECT_EQ(r.answer(2), Verdict::kApplied);
  EXPECT_EQ(r.answer(1), Verdict::kStandby) << "streak 2 of 5: not yet";
  // The backup stalls from here; the primary answers on.
  r.next();
  EXPECT_EQ(r.answer(1), Verdict::kStandby) << "the backup answered the state before this one: not gone yet";
  r.next();
  ControllerSwitch sw;
  EXPECT_EQ(r.answer(1, 1.0, 100000, &sw), Verdict::kApplied) << "the backup missed a state: the primary, at once";
  EXPECT_EQ(sw.from, 2u);
  EXPECT_EQ(sw.to, 1u);
  EXPECT_EQ(sw.why, SwitchWhy::kFailover) << "a failover to the primary, not a failback";
  EXPECT_EQ(r.gate.in_command(), 1u);
  r.next();
  EXPECT_EQ(r.answer(2), Verdict::kStandby) << "the returning backup stands by";
  EXPECT_EQ(r.answer(1), Verdict::kApplied);
}

TEST(CommandGate, NeverAppliesAnAnswerToAnOlderStateThanOneApplied) {
  Rig r(pair());
  r.next();
  r.next();
  EXPECT_EQ(r.answer(1), Verdict::kApplied);  // state 2
  EXPECT_EQ(r.answer_state(2, 0), Verdict::kStandby) << "the backup's late answer to state 0";
  EXPECT_EQ(r.gate.in_command(), 1u);
}

TEST(CommandGate, WithoutAListAnyIdIsOneControllerAtATime) {
  Rig r({});
  EXPECT_EQ(r.answer(42), Verdict::kApplied);
  EXPECT_EQ(r.answer(43), Verdict::kStandby);
  EXPECT_EQ(r.gate.count(Verdict::kUnknownController), 0u);
  EXPECT_THROW(CommandGate(GateConfig{.controllers = {1, 1}}, r.states), std::invalid_argument);
  EXPECT_THROW(CommandGate(GateConfig{.controllers = {0}}, r.states), std::invalid_argument);
}

TEST(CommandGate, LockstepHasNoStaleRule) {
  Rig r(pair({.lockstep = true}));
  EXPECT_EQ(r.answer(1, 1.0, 10000 * kMs), Verdict::kApplied);
}

TEST(CommandGate, ACommandFromAnotherModelIsRejectedAndCountedAfterTheIdRule) {
  Rig r(pair({.config_digest = 0xabcdef}));
  const std::int64_t at = r.now + 100000;
  EXPECT_EQ(r.gate.offer({1.0, 0, Rig::stamp(0), 2, 0x123456}, at), Verdict::kConfigMismatch);
  EXPECT_EQ(r.gate.offer({1.0, 0, Rig::stamp(0), 9, 0x123456}, at), Verdict::kUnknownController) << "rule 3 first";
  EXPECT_EQ(r.gate.offer({NAN, 0, Rig::stamp(0), 2, 0x123456}, at), Verdict::kNonFinite) << "rule 1 first";
  EXPECT_EQ(r.gate.offer({1.0, 7, Rig::stamp(7), 2, 0x123456}, at), Verdict::kConfigMismatch) << "before the echo rule";
  EXPECT_EQ(r.gate.offer({1.0, 0, Rig::stamp(0), 1, 0xabcdef}, at), Verdict::kApplied) << "the same digest";
  EXPECT_EQ(r.gate.offer({1.0, 0, Rig::stamp(0), 2, 0}, at), Verdict::kStandby) << "0: not announced, not checked";
  EXPECT_EQ(r.gate.count(Verdict::kConfigMismatch), 2u);
  EXPECT_EQ(r.gate.in_command(), 1u) << "a mismatched controller never takes command";
  EXPECT_STREQ(verdict_name(Verdict::kConfigMismatch), "config_mismatch");
  // A plant that announces nothing checks nothing.
  Rig open(pair());
  EXPECT_EQ(open.gate.offer({1.0, 0, Rig::stamp(0), 1, 0x123456}, open.now + 100000), Verdict::kApplied);
}

TEST(CommandGate, AMismatchedPrimaryNeverTakesCommandFromTheBackup) {
  Rig r(pair({.config_digest = 42}));
  for (int k = 0; k < 20; ++k) {
    EXPECT_EQ(r.gate.offer({1.0, r.seq, Rig::stamp(r.seq), 1, 43}, r.now + 100000), Verdict::kConfigMismatch);
    EXPECT_EQ(r.gate.offer({1.0, r.seq, Rig::stamp(r.seq), 2, 42}, r.now + 150000), Verdict::kApplied);
    r.next();
  }
  EXPECT_EQ(r.gate.in_command(), 2u);
}
