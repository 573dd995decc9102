// The simulated backend through the PlantBackend seam: the lifecycle, the exact zero-order
// hold from the instant of a write, lockstep, and an allocation-free loop path.
#include <gtest/gtest.h>

#include "alloc_counter.h"
#include "model/paper_scenarios.h"
#include "refusal.h"
#include "simulated_plant.h"
#include "timing/periodic.h"

using namespace segway;
using namespace segway::plant;

namespace {
constexpr std::int64_t kPeriod = 1000000;

const SegwayModel model(SegwayParams{});  // every case's plant

BackendSetup setup(bool lockstep) {
  return {.x0 = (Vector6() << 0.0, 0.05, 0.04, 0.0, 0.0, 0.0).finished(), .period_ns = kPeriod, .u0 = 24.0,
          .lockstep = lockstep};
}

/// configure(setup(lockstep)) and activate(), each without an error.
void bring_up(SimulatedPlant& p, bool lockstep = true) {
  ASSERT_EQ(p.configure(setup(lockstep)), BackendError::kNone);
  ASSERT_EQ(p.activate(), BackendError::kNone);
}

/// write(u), then read(m): the first error, or kNone.
BackendError cycle(SimulatedPlant& p, double u, Measurement& m) {
  const BackendError e = p.write(u);
  return e != BackendError::kNone ? e : p.read(m);
}
}  // namespace

TEST(SimulatedPlant, LockstepReadIsOneOfflinePeriodWithTheVoltageWritten) {
  SimulatedPlant p(model, {});
  ASSERT_NO_FATAL_FAILURE(bring_up(p));
  Simulator offline(model, {});
  offline.reset(0.0, setup(true).x0);
  Measurement m;
  ASSERT_EQ(p.read(m), BackendError::kNone);
  EXPECT_EQ(m.t, 0.0) << "the first read is the initial state, at once";
  EXPECT_EQ(m.x, setup(true).x0);
  for (int k = 0; k < 50; ++k) {
    const double u = 3.0 * std::sin(0.3 * k);
    ASSERT_EQ(cycle(p, u, m), BackendError::kNone);
    ASSERT_EQ(offline.step(u, 1e-3), StepStatus::kOk);
    EXPECT_EQ(m.x, offline.state()) << "step " << k;  // the same calls: bit for bit
    EXPECT_DOUBLE_EQ(m.t, offline.time());
  }
}

TEST(SimulatedPlant, RealTimeHoldsEachVoltageFromTheInstantItIsWritten) {
  // The premise is a write some way into the second period and a read at its end. A thread
  // that the machine holds off past a tick (a sanitizer build beside other tests) reads a
  // later tick: then the attempt says nothing, and a fresh one is made (at most 10).
  for (int attempt = 0; attempt < 10; ++attempt) {
    SimulatedPlant p(model, {});
    ASSERT_NO_FATAL_FAILURE(bring_up(p, false));
    Measurement m;
    ASSERT_EQ(p.read(m), BackendError::kNone);
    ASSERT_EQ(p.read(m), BackendError::kNone);  // one period of 0 V
    if (std::abs(m.t - 1e-3) > 1e-12) continue;  // plant time is the tick's wall time since activate()
    // Write 10 V some way into the next period; the instant is known to within the call.
    timing::sleep_until_ns(p.origin_ns() + kPeriod + 400000);
    const std::int64_t before = timing::monotonic_ns();
    ASSERT_EQ(p.write(10.0), BackendError::kNone);
    const std::int64_t after = timing::monotonic_ns();
    ASSERT_EQ(p.read(m), BackendError::kNone);
    if (std::abs(m.t - 2e-3) > 1e-12 || after - p.origin_ns() >= 2 * kPeriod) continue;
    // Offline: the same voltages with the switch at the earliest and latest possible instant.
    auto offline = [&](std::int64_t switch_ns) {
      Simulator s(model, {});
      s.reset(0.0, setup(false).x0);
      const double t_switch = static_cast<double>(switch_ns - p.origin_ns()) * 1e-9;
      EXPECT_EQ(s.step(0.0, t_switch), StepStatus::kOk);
      EXPECT_EQ(s.step(10.0, 2e-3 - t_switch), StepStatus::kOk);
      return s.state();
    };
    const Vector6 early = offline(before), late = offline(after);
    // 10 V held longer spins the wheel further: ω0 lies between the two bounds.
    ASSERT_NE(early[kOmega0], late[kOmega0]);
    EXPECT_LE(m.x[kOmega0], std::max(early[kOmega0], late[kOmega0]) + 1e-9);
    EXPECT_GE(m.x[kOmega0], std::min(early[kOmega0], late[kOmega0]) - 1e-9);
    EXPECT_GT(std::abs(m.x[kOmega0] - offline(p.origin_ns() + kPeriod)[kOmega0]), 1e-6)
        << "a hold from the period's start would differ: the split is at the write";
    return;
  }
  FAIL() << "in 10 attempts the thread never wrote and read within the second period";
}

TEST(SimulatedPlant, TheLoopPathDoesNotAllocate) {
  SimulatedPlant p(model, {});
  ASSERT_NO_FATAL_FAILURE(bring_up(p, false));
  Measurement m;
  ASSERT_EQ(p.read(m), BackendError::kNone);
  ASSERT_EQ(cycle(p, 1.0, m), BackendError::kNone);  // the first integration after a reset
  test::AllocationCounter guard;
  for (int k = 0; k < 200; ++k) ASSERT_EQ(cycle(p, k % 2 ? 2.0 : -2.0, m), BackendError::kNone);
  p.safe_state();
  EXPECT_EQ(guard.count(), 0u);
}

TEST(SimulatedPlant, ActivateBeforeConfigureIsAConfigError) {
  SimulatedPlant p(model, {});
  EXPECT_EQ(p.activate(), BackendError::kConfig);
  EXPECT_NE(std::string(p.error_detail()).find("configure"), std::string::npos);
  EXPECT_STREQ(backend_error_name(BackendError::kVersionMismatch), "version_mismatch");
}

TEST(SimulatedPlant, ARiderStepSwitchesToTheHeavierModelAtItsInstantWithTheStateCarriedOver) {
  // Lockstep, 1 ms periods, the rider 50 -> 80 kg at t = 20.5 ms: inside period 21, so the
  // step splits that period. Offline: the same voltages, model A up to 20.5 ms, model B on.
  SimulatedPlant p(model, {}, parse_scenario("rider:t=0.0205,m2=80"));
  ASSERT_NO_FATAL_FAILURE(bring_up(p));
  const SegwayModel model_b({.m2 = 80.0});
  Simulator a(model, {}), b(model_b, {});
  a.reset(0.0, setup(true).x0);
  Measurement m;
  ASSERT_EQ(p.read(m), BackendError::kNone);
  bool switched = false;
  for (int k = 0; k < 40; ++k) {
    const double u = 2.0 * std::sin(0.2 * k);
    ASSERT_EQ(cycle(p, u, m), BackendError::kNone);
    if (k < 20) {
      ASSERT_EQ(a.step(u, 1e-3), StepStatus::kOk);
      EXPECT_EQ(m.x, a.state()) << "before the step: model A, bit for bit (" << k << ")";
      EXPECT_TRUE(std::isnan(p.rider_step_at()));
    } else if (k == 20) {
      ASSERT_EQ(a.step(u, 0.5e-3), StepStatus::kOk);
      b.reset(a.time(), a.state());
      ASSERT_EQ(b.step(u, 0.5e-3), StepStatus::kOk);
      switched = true;
      EXPECT_NEAR(p.rider_step_at(), 0.0205, 1e-12);
      EXPECT_LT((m.x - b.state()).norm(), 1e-12) << "the step splits the period";
    } else {
      ASSERT_EQ(b.step(u, 1e-3), StepStatus::kOk);
      EXPECT_LT((m.x - b.state()).norm(), 1e-9) << "after the step: model B (" << k << ")";
    }
  }
  ASSERT_TRUE(switched);
  // And the step is a real change: model A alone ends elsewhere.
  for (int k = 20; k < 40; ++k) ASSERT_EQ(a.step(2.0 * std::sin(0.2 * k), k == 20 ? 0.5e-3 : 1e-3), StepStatus::kOk);
  EXPECT_GT((a.state() - b.state()).norm(), 1e-6);
  EXPECT_EQ(p.summary()["scenario"]["rider_m2_after"].get<double>(), 80.0);
}

TEST(SimulatedPlant, TheRiderStepOnTheLoopPathDoesNotAllocate) {
  SimulatedPlant p(model, {}, parse_scenario("rider:t=0.05,m2=80"));
  ASSERT_NO_FATAL_FAILURE(bring_up(p));
  Measurement m;
  ASSERT_EQ(p.read(m), BackendError::kNone);
  ASSERT_EQ(cycle(p, 1.0, m), BackendError::kNone);
  test::AllocationCounter guard;
  // The step at 50 ms is inside this window.
  for (int k = 0; k < 100; ++k) ASSERT_EQ(cycle(p, k % 2 ? 2.0 : -2.0, m), BackendError::kNone);
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_NEAR(p.rider_step_at(), 0.05, 1e-12);
}

TEST(PlantScenario, BadScenariosAreRefusedNamingWhatIsWrong) {
  auto refused = [](const std::string& text, const std::string& what) {
    const std::string said = test::refusal([&] { parse_scenario(text); });
    EXPECT_NE(said.find(what), std::string::npos) << text << ": " << said;
  };
  refused("kick:t=1", "unknown kind 'kick'");
  refused("push:t=1", "push needs torque= and ms=");
  refused("push:t=1,torque=40,ms=0", "ms must be in (0, 10000]");
  refused("push:t=1,torque=4000,ms=10", "|torque| must be <= 1000");
  refused("push:t=1,torque=40,ms=10,link=3", "link must be 1 or 2");
  refused("push:torque=40,ms=10;push:torque=20,ms=10", "one signalled push");
  refused("rider:t=1,m2=60;rider:t=2,m2=70", "one rider step at most");
  refused("push:t=1,torque=40,ms=10,force=3", "unknown key 'force' for push");
  refused("rider", "needs t= and m2=");
  refused("rider:t=4", "needs both t= and m2=");
  refused("rider:t=4,m2=heavy", "m2=heavy is not a number");
  refused("rider:t=4,m2=-3", "m2 must be > 0");
  refused("rider:t=-1,m2=80", "t must be >= 0");
  refused("rider:t=4,m3=80", "unknown key 'm3'");
  refused("rider:t=4,m2", "'m2' is not key=value");
  const PlantScenario ok = parse_scenario("rider:t=4,m2=80");
  ASSERT_TRUE(ok.rider);
  EXPECT_EQ(ok.rider->t, 4.0);
  EXPECT_EQ(ok.rider->m2, 80.0);
  EXPECT_FALSE(parse_scenario("").rider);
  const PlantScenario both = parse_scenario("push:t=6,torque=-30,ms=50;rider:t=4,m2=80;push:t=2,torque=20,ms=100,link=1;push:torque=40,ms=80");
  ASSERT_TRUE(both.rider);
  ASSERT_EQ(both.pushes.size(), 2u);
  EXPECT_EQ(both.pushes[0].t, 2.0) << "by start time";
  EXPECT_EQ(both.pushes[0].link, 1);
  EXPECT_DOUBLE_EQ(both.pushes[1].duration, 0.05);
  EXPECT_EQ(both.pushes[1].torque, -30.0);
  EXPECT_EQ(both.pushes[1].link, 2) << "the rider by default";
  ASSERT_TRUE(both.signal_push);
  EXPECT_EQ(both.signal_push->torque, 40.0);
}

TEST(SimulatedPlant, AScheduledPushIsItsTorqueOnTheLinkOverItsIntervalAndNothingElse) {
  // Lockstep, 1 ms periods; a push of 40 N*m on the upper link from 10.5 ms for 5 ms: it splits
  // periods 10 and 15. Offline: the same voltages, the disturbance (0, 0, 40) over the interval.
  SimulatedPlant p(model, {}, parse_scenario("push:t=0.0105,torque=40,ms=5"));
  ASSERT_NO_FATAL_FAILURE(bring_up(p));
  Simulator offline(model, {}), unpushed(model, {});
  offline.reset(0.0, setup(true).x0);
  unpushed.reset(0.0, setup(true).x0);
  Measurement m;
  ASSERT_EQ(p.read(m), BackendError::kNone);
  const Vector3 push(0.0, 0.0, 40.0);
  for (int k = 0; k < 30; ++k) {
    const double u = 2.0 * std::sin(0.2 * k);
    ASSERT_EQ(cycle(p, u, m), BackendError::kNone);
    ASSERT_EQ(unpushed.step(u, 1e-3), StepStatus::kOk);
    if (k == 10 || k == 15) {  // split at the push's start, then its end
      offline.set_disturbance(k == 10 ? Vector3::Zero() : push);
      ASSERT_EQ(offline.step(u, 0.5e-3), StepStatus::kOk);
      offline.set_disturbance(k == 10 ? push : Vector3::Zero());
      ASSERT_EQ(offline.step(u, 0.5e-3), StepStatus::kOk);
    } else {
      offline.set_disturbance(k > 10 && k < 15 ? push : Vector3::Zero());
      ASSERT_EQ(offline.step(u, 1e-3), StepStatus::kOk);
    }
    EXPECT_LT((m.x - offline.state()).norm(), 1e-9) << "period " << k;
    if (k < 10) EXPECT_EQ(m.x, unpushed.state()) << "before the push nothing changes (" << k << ")";
  }
  // The upper link turned the way it was pushed, and the lower one less.
  const Vector6 d = m.x - unpushed.state();
  EXPECT_GT(d[kOmega2], 0.02) << d.transpose();
  EXPECT_GT(d[kOmega2], std::abs(d[kOmega1]));
  EXPECT_EQ(p.summary()["scenario"]["pushes_reached"].get<int>(), 1);
}

TEST(SimulatedPlant, ASignalledPushStartsAtTheNextIntegrationAndAllocatesNothing) {
  SimulatedPlant p(model, {}, parse_scenario("push:torque=-30,ms=20,link=1"));
  SimulatedPlant quiet(model, {});
  for (SimulatedPlant* q : {&p, &quiet}) ASSERT_NO_FATAL_FAILURE(bring_up(*q));
  Measurement m, mq;
  ASSERT_EQ(p.read(m), BackendError::kNone);
  ASSERT_EQ(quiet.read(mq), BackendError::kNone);
  for (SimulatedPlant* q : {&p, &quiet})  // CVODE allocates on its first integration
    ASSERT_EQ(cycle(*q, 1.0, q == &p ? m : mq), BackendError::kNone);
  test::AllocationCounter guard;
  for (int k = 1; k < 60; ++k) {
    if (k == 20) p.request_push();  // as the SIGUSR1 handler does
    ASSERT_EQ(cycle(p, 1.0, m), BackendError::kNone);
    ASSERT_EQ(cycle(quiet, 1.0, mq), BackendError::kNone);
    if (k < 20) ASSERT_EQ(m.x, mq.x) << k;
  }
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_EQ(p.pushes_signalled(), 1u);
  EXPECT_LT(m.x[kOmega1] - mq.x[kOmega1], -0.01) << "the lower link turned clockwise, as pushed";
  const auto j = p.summary()["scenario"];
  EXPECT_EQ(j["pushes_signalled"].get<int>(), 1);
  EXPECT_NEAR(j["pushes_signalled_at_t"][0].get<double>(), 0.020, 1e-12) << "from the period after the signal";
}

TEST(SimulatedPlant, ARiderStepOnAPeriodsBoundaryIsMadeWhereverRoundingPutsIt) {
  // t = 20 ms after 20 periods of 1 ms: the plant time lands a few ulps either side of the
  // step, and a split that close is no step CVODE can make (it failed the loop in CI: "CVODE
  // could not advance the model at t = 4.000000 s"). Every step time near a boundary works.
  for (const double t_step : {0.02, 0.02 + 1e-16, 0.02 - 1e-16, 0.02 + 5e-10, 0.02 - 5e-10, 0.0, 0.001}) {
    char text[64];
    std::snprintf(text, sizeof text, "rider:t=%.17g,m2=80", t_step);
    SimulatedPlant p(model, {}, parse_scenario(text));
    ASSERT_NO_FATAL_FAILURE(bring_up(p));
    Measurement m;
    ASSERT_EQ(p.read(m), BackendError::kNone);
    for (int k = 0; k < 40; ++k)
      ASSERT_EQ(cycle(p, 1.0, m), BackendError::kNone) << text << " at period " << k << ": " << p.error_detail();
    EXPECT_NEAR(p.rider_step_at(), t_step, 1e-9) << text;
    EXPECT_NEAR(m.t, 0.04, 1e-12) << text << ": no plant time lost";
  }
}
