// The control path allocates nothing: one controller step and one 1 ms plant step.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "alloc_counter.h"
#include "analysis/envelope.h"
#include "control/rider_envelope.h"
#include "control/law_factory.h"
#include "sim/simulator.h"
#include "states.h"

using namespace segway;

TEST(Allocation, CounterSeesAllocations) {  // the guard itself works
  test::AllocationCounter c;
  std::vector<int> v(static_cast<std::size_t>(std::rand() % 5 + 3));  // not elided
  EXPECT_GT(v.size(), 2u);
  EXPECT_GE(c.count(), 1u);
}

TEST(Allocation, ControllerStepAllocatesNothingForEveryLaw) {
  const SegwayModel m{SegwayParams{}};
  for (const auto name : known_laws()) {
    const auto law = make_control_law(m, {.law = std::string(name)});
    Vector6 x = (Vector6() << 0.1, 0.2, -0.1, 1.0, 0.3, -0.2).finished();
    double sink = 0;
    test::AllocationCounter c;
    for (int i = 0; i < 1000; ++i) {
      x[kPhi1] = 0.4 * std::sin(0.01 * i);  // through the saturated and the linear regions
      sink += law->voltage(x);
    }
    EXPECT_EQ(c.count(), 0u) << name;
    EXPECT_TRUE(std::isfinite(sink)) << name;
  }
}

TEST(Allocation, PlantStepAllocatesNothing) {
  const SegwayModel m{SegwayParams{}};
  const auto law = make_control_law(m, pole_placement_spec(2.0, true));
  Simulator sim(m);
  sim.reset(0.0, (Vector6() << 0.0, 0.2, -0.2, 6.0, 0.0, 0.0).finished());
  ASSERT_EQ(sim.step(1.0, 1e-3), StepStatus::kOk);  // first step after reset
  test::AllocationCounter c;
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(sim.step(law->voltage(sim.state()), 1e-3), StepStatus::kOk);
  EXPECT_EQ(c.count(), 0u);
}

TEST(Allocation, TheSupervisorsEnvelopeAllocatesNothingWithOneOrTwoModesAndItsUncertainty) {
  // The supervisor's status loop runs it beyond margin_safe_stop: every model of the envelope
  // (the model and its 16 uncertainty corners), to a fall, a recovery or the horizon.
  for (const double m2 : {50.0, 80.0}) {
    const SegwayModel m({.m2 = m2});
    const RecoveryEnvelope envelope(m, *analyze_controllability(m).region, {}, 0.05);
    ASSERT_EQ(envelope.models(), 17u);
    const Vector6 lost = test::lean(40 * M_PI / 180);  // no model recovers it: all 17 run
    const Vector6 edge = test::lean(0.99 * envelope.region().limit_angle);
    test::AllocationCounter c;
    const bool a = envelope.recovers(lost);
    const bool b = envelope.recovers(edge);
    EXPECT_EQ(c.count(), 0u) << "m2 = " << m2;
    EXPECT_FALSE(a);
    EXPECT_TRUE(b) << "m2 = " << m2;
  }
}

TEST(Allocation, TheEstimatedRidersEnvelopeAllocatesNothing) {
  // With controller.rider.online the status loop judges the estimated rider's region: full
  // voltage on that rider's 17 models, to a fall or the horizon.
  const RiderEnvelope envelope(SegwayParams{}, RiderSpec{}, {}, 0.05);
  const Vector6 lost = test::lean(40 * M_PI / 180);
  for (const double m2 : {42.0, 100.0, 120.0}) {
    const Vector6 edge = test::lean(0.99 * envelope.envelope(envelope.nearest(m2)).region().limit_angle);
    test::AllocationCounter c;
    const bool a = envelope.recovers(lost, m2);
    const bool b = envelope.recovers(edge, m2);
    EXPECT_EQ(c.count(), 0u) << "m2 = " << m2;
    EXPECT_FALSE(a);
    EXPECT_TRUE(b) << "m2 = " << m2;
  }
}
