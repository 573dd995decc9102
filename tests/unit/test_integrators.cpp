// The fixed-step RK4 path of Simulator::step against CVODE, the reference, on the paper's
// Fig. 4 transient: the sampled loop (1 kHz, zero-order hold, |u| <= 24 V) with the shipped
// law, each integrator in its own closed loop (fed one open-loop voltage sequence, any
// difference would grow with the unstable mode; closed, the loop keeps them together).
#include <gtest/gtest.h>

#include "control/law_factory.h"
#include "model/paper_scenarios.h"
#include "sim/simulator.h"

using namespace segway;

TEST(Integrators, Rk4FollowsCvodeOnTheFig4TransientToOneMicroradian) {
  const SegwayModel model{SegwayParams{}};
  const auto law = make_control_law(model, ControllerSpec{});  // maxdoa, saturated
  SimulatorOptions rk4{.integrator = Integrator::kRk4};
  Simulator ref(model), fast(model, rk4);
  ref.reset(0.0, fig4_initial_state());
  fast.reset(0.0, fig4_initial_state());
  double max_angle_err = 0, max_rate_err = 0;
  bool saturated = false;
  for (int k = 0; k < 8000; ++k) {
    const double u = law->voltage(ref.state());
    saturated |= std::abs(u) >= 24.0 - 1e-9;
    ASSERT_EQ(ref.step(u, 1e-3), StepStatus::kOk);
    ASSERT_EQ(fast.step(law->voltage(fast.state()), 1e-3), StepStatus::kOk);
    const Vector6 d = (ref.state() - fast.state()).cwiseAbs();
    max_angle_err = std::max(max_angle_err, d.head<3>().maxCoeff());
    max_rate_err = std::max(max_rate_err, d.tail<3>().maxCoeff());
  }
  EXPECT_TRUE(saturated) << "the transient runs into the bound: the hard case";
  EXPECT_NEAR(fast.time(), ref.time(), 1e-12);
  EXPECT_LT(max_angle_err, 1e-6) << "rad";
  EXPECT_LT(max_rate_err, 1e-5) << "rad/s";
  std::cout << "RK4 (50 µs sub-steps) vs CVODE over 8 s: max |Δφ| " << max_angle_err << " rad, max |Δω| "
            << max_rate_err << " rad/s\n";
}

TEST(Integrators, Rk4SplitsAnyIntervalIntoSubStepsAndRefusesBadInput) {
  const SegwayModel model{SegwayParams{}};
  SimulatorOptions rk4{.integrator = Integrator::kRk4};
  Simulator a(model, rk4), b(model, rk4);
  a.reset(0.0, fig4_initial_state());
  b.reset(0.0, fig4_initial_state());
  // 1 ms in one call equals 1 ms as 0.4 + 0.6 ms only to integration error (different sub-steps).
  ASSERT_EQ(a.step(5.0, 1e-3), StepStatus::kOk);
  ASSERT_EQ(b.step(5.0, 4e-4), StepStatus::kOk);
  ASSERT_EQ(b.step(5.0, 6e-4), StepStatus::kOk);
  EXPECT_LT((a.state() - b.state()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(a.step(NAN, 1e-3), StepStatus::kInvalidInput);
  EXPECT_EQ(a.step(1.0, 0.0), StepStatus::kInvalidInput);
  rk4.rk4_max_step = 0;
  EXPECT_THROW(Simulator(model, rk4), std::invalid_argument);
}
