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
  SimulatedPlant p(model, {});
  ASSERT_EQ(p.configure(setup(false)), BackendError::kNone);
  ASSERT_EQ(p.activate(), BackendError::kNone);
  Measurement m;
  ASSERT_EQ(p.read(m), BackendError::kNone);
  ASSERT_EQ(p.read(m), BackendError::kNone);  // one period of 0 V
  EXPECT_NEAR(m.t, 1e-3, 1e-12) << "plant time is the tick's wall time since activate()";
  // Write 10 V some way into the next period; the instant is known to within the call.
  timing::sleep_until_ns(p.origin_ns() + kPeriod + 400000);
  const std::int64_t before = timing::monotonic_ns();
  ASSERT_EQ(p.write(10.0), BackendError::kNone);
  const std::int64_t after = timing::monotonic_ns();
  ASSERT_EQ(p.read(m), BackendError::kNone);
  ASSERT_NEAR(m.t, 2e-3, 1e-12);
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
