// The simulated backend through the PlantBackend seam: the lifecycle, the exact zero-order
// hold from the instant of a write, lockstep, and an allocation-free loop path.
#include <gtest/gtest.h>

#include "alloc_counter.h"
#include "model/paper_scenarios.h"
#include "simulated_plant.h"
#include "timing/periodic.h"

using namespace segway;
using namespace segway::plant;

namespace {
constexpr std::int64_t kPeriod = 1000000;

BackendSetup setup(bool lockstep) {
  BackendSetup s;
  s.x0 << 0.0, 0.05, 0.04, 0.0, 0.0, 0.0;
  s.period_ns = kPeriod;
  s.u0 = 24.0;
  s.lockstep = lockstep;
  return s;
}
}  // namespace

TEST(SimulatedPlant, LockstepReadIsOneOfflinePeriodWithTheVoltageWritten) {
  const SegwayModel model(SegwayParams{});
  SimulatedPlant p(model, {});
  ASSERT_EQ(p.configure(setup(true)), BackendError::kNone);
  ASSERT_EQ(p.activate(), BackendError::kNone);
  Simulator offline(model, {});
  offline.reset(0.0, setup(true).x0);
  Measurement m;
  ASSERT_EQ(p.read(m), BackendError::kNone);
  EXPECT_EQ(m.t, 0.0) << "the first read is the initial state, at once";
  EXPECT_EQ(m.x, setup(true).x0);
  for (int k = 0; k < 50; ++k) {
    const double u = 3.0 * std::sin(0.3 * k);
    ASSERT_EQ(p.write(u), BackendError::kNone);
    ASSERT_EQ(p.read(m), BackendError::kNone);
    ASSERT_EQ(offline.step(u, 1e-3), StepStatus::kOk);
    EXPECT_EQ(m.x, offline.state()) << "step " << k;  // the same calls: bit for bit
    EXPECT_DOUBLE_EQ(m.t, offline.time());
  }
}

TEST(SimulatedPlant, RealTimeHoldsEachVoltageFromTheInstantItIsWritten) {
  const SegwayModel model(SegwayParams{});
  // The premise is a write some way into the second period and a read at its end. A thread
  // that the machine holds off past a tick (a sanitizer build beside other tests) reads a
  // later tick: then the attempt says nothing, and a fresh one is made (at most 10).
  for (int attempt = 0; attempt < 10; ++attempt) {
    SimulatedPlant p(model, {});
    ASSERT_EQ(p.configure(setup(false)), BackendError::kNone);
    ASSERT_EQ(p.activate(), BackendError::kNone);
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
  const SegwayModel model(SegwayParams{});
  SimulatedPlant p(model, {});
  ASSERT_EQ(p.configure(setup(false)), BackendError::kNone);
  ASSERT_EQ(p.activate(), BackendError::kNone);
  Measurement m;
  ASSERT_EQ(p.read(m), BackendError::kNone);
  ASSERT_EQ(p.write(1.0), BackendError::kNone);  // the first integration after a reset
  ASSERT_EQ(p.read(m), BackendError::kNone);
  test::AllocationCounter guard;
  for (int k = 0; k < 200; ++k) {
    ASSERT_EQ(p.write(k % 2 ? 2.0 : -2.0), BackendError::kNone);
    ASSERT_EQ(p.read(m), BackendError::kNone);
  }
  p.safe_state();
  EXPECT_EQ(guard.count(), 0u);
}

TEST(SimulatedPlant, ActivateBeforeConfigureIsAConfigError) {
  const SegwayModel model(SegwayParams{});
  SimulatedPlant p(model, {});
  EXPECT_EQ(p.activate(), BackendError::kConfig);
  EXPECT_NE(std::string(p.error_detail()).find("configure"), std::string::npos);
  EXPECT_STREQ(backend_error_name(BackendError::kVersionMismatch), "version_mismatch");
}

TEST(SimulatedPlant, ARiderStepSwitchesToTheHeavierModelAtItsInstantWithTheStateCarriedOver) {
  // Lockstep, 1 ms periods, the rider 50 -> 80 kg at t = 20.5 ms: inside period 21, so the
  // step splits that period. Offline: the same voltages, model A up to 20.5 ms, model B on.
  const SegwayModel model(SegwayParams{});
  SimulatedPlant p(model, {}, parse_scenario("rider:t=0.0205,m2=80"));
  ASSERT_EQ(p.configure(setup(true)), BackendError::kNone);
  ASSERT_EQ(p.activate(), BackendError::kNone);
  SegwayParams heavy;
  heavy.m2 = 80.0;
  const SegwayModel model_b(heavy);
  Simulator a(model, {}), b(model_b, {});
  a.reset(0.0, setup(true).x0);
  Measurement m;
  ASSERT_EQ(p.read(m), BackendError::kNone);
  bool switched = false;
  for (int k = 0; k < 40; ++k) {
    const double u = 2.0 * std::sin(0.2 * k);
    ASSERT_EQ(p.write(u), BackendError::kNone);
    ASSERT_EQ(p.read(m), BackendError::kNone);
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
  const SegwayModel model(SegwayParams{});
  SimulatedPlant p(model, {}, parse_scenario("rider:t=0.05,m2=80"));
  ASSERT_EQ(p.configure(setup(true)), BackendError::kNone);
  ASSERT_EQ(p.activate(), BackendError::kNone);
  Measurement m;
  ASSERT_EQ(p.read(m), BackendError::kNone);
  ASSERT_EQ(p.write(1.0), BackendError::kNone);
  ASSERT_EQ(p.read(m), BackendError::kNone);
  test::AllocationCounter guard;
  for (int k = 0; k < 100; ++k) {  // the step at 50 ms is inside this window
    ASSERT_EQ(p.write(k % 2 ? 2.0 : -2.0), BackendError::kNone);
    ASSERT_EQ(p.read(m), BackendError::kNone);
  }
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_NEAR(p.rider_step_at(), 0.05, 1e-12);
}

TEST(PlantScenario, BadScenariosAreRefusedNamingWhatIsWrong) {
  auto refused = [](const std::string& text, const std::string& what) {
    try {
      parse_scenario(text);
      ADD_FAILURE() << text << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << text << ": " << e.what();
    }
  };
  refused("push:t=1", "unknown kind 'push'");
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
}

TEST(SimulatedPlant, ARiderStepOnAPeriodsBoundaryIsMadeWhereverRoundingPutsIt) {
  // t = 20 ms after 20 periods of 1 ms: the plant time lands a few ulps either side of the
  // step, and a split that close is no step CVODE can make (it failed the loop in CI: "CVODE
  // could not advance the model at t = 4.000000 s"). Every step time near a boundary works.
  const SegwayModel model(SegwayParams{});
  for (const double t_step : {0.02, 0.02 + 1e-16, 0.02 - 1e-16, 0.02 + 5e-10, 0.02 - 5e-10, 0.0, 0.001}) {
    char text[64];
    std::snprintf(text, sizeof text, "rider:t=%.17g,m2=80", t_step);
    SimulatedPlant p(model, {}, parse_scenario(text));
    ASSERT_EQ(p.configure(setup(true)), BackendError::kNone);
    ASSERT_EQ(p.activate(), BackendError::kNone);
    Measurement m;
    ASSERT_EQ(p.read(m), BackendError::kNone);
    for (int k = 0; k < 40; ++k) {
      ASSERT_EQ(p.write(1.0), BackendError::kNone);
      ASSERT_EQ(p.read(m), BackendError::kNone) << text << " at period " << k << ": " << p.error_detail();
    }
    EXPECT_NEAR(p.rider_step_at(), t_step, 1e-9) << text;
    EXPECT_NEAR(m.t, 0.04, 1e-12) << text << ": no plant time lost";
  }
}
