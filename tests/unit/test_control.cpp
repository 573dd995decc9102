// Pole placement through the Frobenius form, the Fig. 4 transient, the basin map.
#include <gtest/gtest.h>

#include "studies/basin.h"
#include "control/law_factory.h"
#include "control/pole_placement.h"
#include "model/paper_scenarios.h"
#include "sim/sampled_loop.h"
#include "states.h"

using namespace segway;

namespace {
const SegwayModel m{SegwayParams{}};  // the paper's plant, every case's
}  // namespace

TEST(PolePlacement, DistinctPolesLandWhereAsked) {
  const LinearModel lin = linearize(m);
  Eigen::VectorXcd poles(6);
  poles << -1.0, -2.0, -3.0, -4.0, std::complex<double>(-2.5, 1.5), std::complex<double>(-2.5, -1.5);
  const auto K = place_poles(lin, poles);
  Eigen::VectorXcd got = closed_loop_eigenvalues(lin, K);
  for (Eigen::Index i = 0; i < poles.size(); ++i) EXPECT_LT(test::nearest(got, poles[i]), 1e-6) << "pole " << poles[i];
}

TEST(PolePlacement, SixfoldPoleGivesTheDesiredCharacteristicPolynomial) {
  // A 6-fold eigenvalue is defective: rounding ε moves it by ~ε^(1/6), so it is checked
  // through the characteristic polynomial, which is well conditioned, not eigen by eigen.
  const LinearModel lin = linearize(m);
  for (double lambda0 : {2.0, 3.0}) {
    const auto K = place_poles_at(lin, lambda0);
    const Eigen::VectorXd got = characteristic_polynomial(lin.A - lin.B * K);
    const Eigen::VectorXd want = poly_from_roots(Eigen::VectorXcd::Constant(6, -lambda0));
    for (int k = 0; k < 7; ++k) EXPECT_NEAR(got[k], want[k], 1e-6 * std::abs(want[k])) << "coefficient " << k;
    const Eigen::VectorXcd ev = closed_loop_eigenvalues(lin, K);
    for (Eigen::Index i = 0; i < ev.size(); ++i) EXPECT_LT(std::abs(ev[i] + lambda0), 0.1);
  }
}

TEST(PolePlacement, RefusesBadPoles) {
  const LinearModel lin = linearize(m);
  EXPECT_THROW(place_poles(lin, Eigen::VectorXcd::Constant(5, -1.0)), std::invalid_argument);
  Eigen::VectorXcd unpaired = Eigen::VectorXcd::Constant(6, -1.0);
  unpaired[0] = std::complex<double>(-1, 1);
  EXPECT_THROW(place_poles(lin, unpaired), std::invalid_argument);
  EXPECT_THROW(place_poles_at(lin, -3.0), std::invalid_argument);
  Eigen::VectorXcd unbalanced = Eigen::VectorXcd::Constant(6, -1.0);
  unbalanced[0] = unbalanced[1] = std::complex<double>(-1, 1);  // two of a+bi, one a-bi
  unbalanced[2] = std::complex<double>(-1, -1);
  EXPECT_THROW(place_poles(lin, unbalanced), std::invalid_argument);
}

TEST(Fig4, UnsaturatedTransientConvergesToUpright) {
  const auto law = make_control_law(m, pole_placement_spec(3.0, false));
  Simulator sim(m);
  sim.reset(0.0, fig4_initial_state());
  double max_u = 0;
  ASSERT_EQ(run_sampled_loop(sim, *law, 1e-3, 10000, false, [&](const LoopSample& s) { max_u = std::max(max_u, std::abs(s.u)); }),
            StepStatus::kOk);
  EXPECT_LT(sim.state().norm(), 1e-4) << sim.state().transpose();
  EXPECT_GT(max_u, m.params().motor.u0) << "Fig. 4 is the unbounded loop: it exceeds u0";
}

TEST(Fig4, BoundedVoltageWithLambda0ThreeFallsButLambda0TwoCatches) {
  // Documents the demo's choice: the paper's λ0 = 3 needs ~57 V from this state.
  for (const auto& [lambda0, should_catch] : {std::pair{3.0, false}, std::pair{2.0, true}}) {
    const auto law = make_control_law(m, pole_placement_spec(lambda0, true));
    Simulator sim(m);
    sim.reset(0.0, fig4_initial_state());
    double max_phi = 0;
    run_sampled_loop(sim, *law, 1e-3, 10000, true,
                     [&](const LoopSample& s) { max_phi = std::max(max_phi, std::abs(s.x[kPhi1])); });
    EXPECT_EQ(max_phi < M_PI / 2 && sim.state().norm() < 1e-2, should_catch) << "lambda0 = " << lambda0;
  }
}

TEST(Basin, SuccessSetIsCertifiedOnTheNonlinearModel) {
  const auto law = make_control_law(m, pole_placement_spec(3.0, true));
  const SuccessSet set = make_success_set(m, *law);
  EXPECT_GT(set.level, 0);
  for (double fraction : {1.0, 0.3, 0.01})
    EXPECT_LT(certify_success_set(m, *law, set, 20000, fraction), 0.0) << "V must decrease at level fraction " << fraction;
  // The check is not vacuous: far beyond the set the bounded voltage cannot make V decrease.
  SuccessSet huge = set;
  huge.level *= 1e4;
  EXPECT_GT(certify_success_set(m, *law, huge, 20000), 0.0);
}

TEST(Basin, MapIsInsideTheStripAndNotEmpty) {
  const auto law = make_control_law(m, pole_placement_spec(2.0, true));
  const auto strip = *analyze_controllability(m).strip;
  BasinGrid g{.phi1_min = -1.5 * strip.limit_angle, .phi1_max = 1.5 * strip.limit_angle,
              .omega1_min = -1.5 * strip.limit_rate, .omega1_max = 1.5 * strip.limit_rate,
              .n_phi1 = 21, .n_omega1 = 21, .horizon = 20.0};
  const BasinMap map = compute_basin(m, *law, strip, g);
  EXPECT_GT(map.coverage(), 0.5);
  // Deep inside the strip everything is caught.
  for (const auto& p : map.points)
    if (strip.margin(start_state(p)) < 0.25) EXPECT_EQ(p.result, BasinResult::kSuccess) << p.phi1 << ", " << p.omega1;
  // Far outside the strip nothing can be caught.
  int far_success = 0;
  for (const auto& p : map.points)
    if (strip.margin(start_state(p)) > 1.2 && p.result == BasinResult::kSuccess) ++far_success;
  EXPECT_EQ(far_success, 0);
  // The origin succeeds.
  const auto& centre = map.points[10 * 21 + 10];
  EXPECT_EQ(centre.result, BasinResult::kSuccess);
}
