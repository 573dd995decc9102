// The laws beyond the paper's pole placement: LQR, the bounded-voltage modal law (maxdoa),
// the factory, the basin of any law, the nonlinear domain, and the supervisor's envelope.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "studies/basin.h"
#include "analysis/envelope.h"
#include "control/rider.h"
#include "control/rider_envelope.h"
#include "studies/robustness.h"
#include "config/config.h"
#include "control/law_factory.h"
#include "control/lqr.h"
#include "control/maxdoa.h"
#include "control/pole_placement.h"
#include "model/paper_scenarios.h"
#include "refusal.h"
#include "sim/sampled_loop.h"
#include "states.h"

using namespace segway;

namespace {
ControllerSpec spec_of(const char* law) { return {.law = law}; }
SegwayModel plant(double c0, double b0) { return SegwayModel({.c0 = c0, .b0 = b0}); }
using test::nearest;
}  // namespace

TEST(Lqr, SolvesTheRiccatiEquationAndStabilises) {
  const LinearModel lin = linearize(SegwayModel(SegwayParams{}));
  const LqrSpec s;
  const Matrix6 Q = Eigen::Map<const Vector6>(s.q.data()).asDiagonal();
  const LqrResult r = linear_quadratic_regulator(lin, Q, s.r);
  const Matrix6 residual = lin.A.transpose() * r.S + r.S * lin.A - r.S * lin.B * lin.B.transpose() * r.S / s.r + Q;
  EXPECT_LT(residual.norm(), 1e-8 * (1.0 + r.S.norm()));
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix6>(r.S).eigenvalues().minCoeff(), 0.0);
  EXPECT_LT(closed_loop_eigenvalues(lin, r.K).real().maxCoeff(), -1e-3);
  EXPECT_THROW(linear_quadratic_regulator(lin, Q, 0.0), std::invalid_argument);
  EXPECT_THROW(linear_quadratic_regulator(lin, -Q, 1.0), std::invalid_argument);
}

TEST(MaxDoa, MovesOnlyTheUnstableAndTheWheelMode) {
  // Unsaturated, the closed loop keeps the plant's four stable eigenvalues, moves λ1 to −α
  // and the wheel's 0 to −ε: no authority is spent on modes that decay by themselves.
  for (double c0 : {100.0, 500.0}) {
    const SegwayModel m = plant(c0, 5.0);
    const LinearModel lin = linearize(m);
    const auto ca = analyze_controllability(m);
    const MaxDoaSpec spec;
    const MaxDoaLaw law(lin, *ca.strip, m.params().motor.u0, spec, true);
    const Eigen::VectorXcd cl = closed_loop_eigenvalues(lin, law.linear_gain());
    EXPECT_LT(nearest(cl, -spec.unstable_rate), 1e-6) << "c0 " << c0;
    EXPECT_LT(nearest(cl, -spec.wheel_rate), 1e-6) << "c0 " << c0;
    for (Eigen::Index i = 0; i < ca.eigenvalues.size(); ++i) {
      const auto ev = ca.eigenvalues[i];
      if (ev.real() < -1e-6) EXPECT_LT(nearest(cl, ev), 1e-6) << "stable eigenvalue " << ev << " moved, c0 " << c0;
    }
    EXPECT_LT((linear_gain(law) - law.linear_gain()).norm(), 1e-6 * law.linear_gain().norm());
  }
}

TEST(MaxDoa, NeverCommandsBeyondTheBound) {
  const SegwayModel m{SegwayParams{}};
  const auto law = make_control_law(m, spec_of("maxdoa"));
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> angle(-1.5, 1.5), rate(-20, 20);
  double largest = 0;
  for (int i = 0; i < 100000; ++i) {
    Vector6 x;
    x << 10 * angle(rng), angle(rng), angle(rng), rate(rng), rate(rng), rate(rng);
    const double u = law->voltage(x);
    ASSERT_TRUE(std::isfinite(u));
    largest = std::max(largest, std::abs(u));
  }
  EXPECT_LE(largest, m.params().motor.u0);
  EXPECT_EQ(largest, m.params().motor.u0) << "the sample reached the bound, so the check is not vacuous";
}

TEST(MaxDoa, RefusesImpossibleParameters) {
  const SegwayModel m{SegwayParams{}};
  for (auto bad : {MaxDoaSpec{.unstable_rate = 0}, MaxDoaSpec{.wheel_rate = -1}, MaxDoaSpec{.wheel_authority = 1.0},
                   MaxDoaSpec{.wheel_authority = 0.0}, MaxDoaSpec{.catch_rate = 0.0}, MaxDoaSpec{.catch_rate = NAN}}) {
    EXPECT_THROW(make_control_law(m, {.maxdoa = bad}), std::invalid_argument);
  }
  // A plant with two unstable modes (a soft joint) has no strip: maxdoa designs its two-mode
  // form (TwoModeLaw), and the linear closed loop is stable.
  const SegwayModel soft = plant(50.0, 5.0);
  ASSERT_EQ(analyze_controllability(soft).unstable_count, 2);
  const auto law = make_control_law(soft, spec_of("maxdoa"));
  EXPECT_LT(closed_loop_eigenvalues(linearize(soft), linear_gain(*law)).real().maxCoeff(), 0.0);
  EXPECT_NE(describe_law(soft, spec_of("maxdoa")).find("two unstable modes"), std::string::npos);
}

TEST(Factory, BuildsEveryLawAndRefusesAnUnknownOneNamingTheKnown) {
  const SegwayModel m{SegwayParams{}};
  for (const auto name : known_laws()) {
    const auto law = make_control_law(m, spec_of(std::string(name).c_str()));
    ASSERT_TRUE(law);
    EXPECT_LT(closed_loop_eigenvalues(linearize(m), linear_gain(*law)).real().maxCoeff(), 0.0) << name;
    EXPECT_FALSE(describe_law(m, spec_of(std::string(name).c_str())).empty());
  }
  EXPECT_EQ(canonical_law_name("pole"), "pole_placement");
  const std::string what = test::refusal([&] { make_control_law(m, spec_of("bang_bang")); });
  EXPECT_NE(what.find("unknown law 'bang_bang' (known: pole_placement, lqr, maxdoa)"), std::string::npos) << what;
  // The factory's pole placement is the Frobenius design.
  const auto pole = make_control_law(m, pole_placement_spec(3.0));
  EXPECT_LT((linear_gain(*pole) - place_poles_at(linearize(m), 3.0)).norm(), 1e-5 * place_poles_at(linearize(m), 3.0).norm());
}

TEST(MaxDoa, TheShippedConfigUsesIt) {
  const auto cfg = config::load_config(SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml");
  EXPECT_EQ(cfg.controller.law, "maxdoa");
}

TEST(MaxDoa, CatchesTheFig4StateUnderTheBoundWithTheWheelBack) {
  const SegwayModel m{SegwayParams{}};
  const auto law = make_control_law(m, spec_of("maxdoa"));
  Simulator sim(m);
  sim.reset(0.0, fig4_initial_state());
  double max_u = 0, max_phi = 0, settled_at = -1;
  run_sampled_loop(sim, *law, 1e-3, 20000, true, [&](const LoopSample& s) {
    max_u = std::max(max_u, std::abs(s.u));
    max_phi = std::max({max_phi, std::abs(s.x[kPhi1]), std::abs(s.x[kPhi2])});
    const bool near = std::abs(s.x[kPhi0]) < 0.05 && std::abs(s.x[kPhi1]) < 0.01 && std::abs(s.x[kPhi2]) < 0.01;
    if (!near) settled_at = -1;
    else if (settled_at < 0) settled_at = s.t;
  });
  EXPECT_LE(max_u, m.params().motor.u0);
  EXPECT_LT(max_phi, 0.6);
  EXPECT_LT(std::abs(sim.state()[kPhi0]), 0.05);
  EXPECT_LT(sim.state().tail<3>().norm(), 1e-2);
  EXPECT_GT(settled_at, 0.0);
  std::printf("maxdoa from Fig. 4 under the bound: settled (|phi0| < 0.05, |phi1|, |phi2| < 0.01 rad) at %.2f s, "
              "peak |u| %.1f V\n", settled_at, max_u);
}

namespace {
BasinMap basin_of(const SegwayModel& m, const ControllerSpec& s, int n) {
  const auto strip = *analyze_controllability(m).strip;
  return compute_basin(m, *make_control_law(m, s), strip, BasinGrid::around(strip, n, n));
}
}  // namespace

TEST(MaxDoa, BasinCoverageAboveTheMeasuredFloorForSoftAndStiffJoints) {
  // Measured on this 31x31 grid: maxdoa 0.971 (c0 = 100) and 0.977 (c0 = 500), LQR 0.940 /
  // 0.898, pole placement at −3 0.654 / 0.260 (the 101x101 numbers are in docs/controllers.md).
  for (double c0 : {100.0, 500.0}) {
    const SegwayModel m = plant(c0, 5.0);
    const double maxdoa = basin_of(m, spec_of("maxdoa"), 31).coverage();
    const double lqr = basin_of(m, spec_of("lqr"), 31).coverage();
    const double pole = basin_of(m, pole_placement_spec(3.0), 31).coverage();
    EXPECT_GE(maxdoa, 0.96) << "c0 " << c0;
    EXPECT_GT(maxdoa, lqr) << "c0 " << c0;
    EXPECT_GT(lqr, pole) << "c0 " << c0;
  }
}

TEST(MaxDoa, EverySuccessReallySettlesWhenSimulatedOnItsOwn) {
  // The basin map stops a run when it enters the certified set; here every success is run
  // to the full horizon with a fresh simulator and must end upright, at rest, wheel home.
  const SegwayModel m{SegwayParams{}};
  const auto law = make_control_law(m, spec_of("maxdoa"));
  const auto strip = *analyze_controllability(m).strip;
  const BasinMap map = compute_basin(m, *law, strip, BasinGrid::around(strip, 15, 15));
  Simulator sim(m, {.rtol = 1e-8, .atol = 1e-10});
  int checked = 0;
  for (const auto& p : map.points) {
    if (p.result != BasinResult::kSuccess) continue;
    sim.reset(0.0, start_state(p));
    sim.run_closed_loop(*law, 20.0, [](double, const Vector6&) { return false; });
    const Vector6& x = sim.state();
    EXPECT_LT(std::abs(x[kPhi0]), 0.05) << p.phi1 << ", " << p.omega1;
    EXPECT_LT(x.segment<2>(kPhi1).cwiseAbs().maxCoeff(), 1e-3) << p.phi1 << ", " << p.omega1;
    EXPECT_LT(x.tail<3>().cwiseAbs().maxCoeff(), 1e-2) << p.phi1 << ", " << p.omega1;
    ++checked;
  }
  EXPECT_GT(checked, 50);
}

TEST(Domain, ContainsEveryLawsBasinAndFindsRecoverableStatesTheStripMisses) {
  const SegwayModel m{SegwayParams{}};
  const auto strip = *analyze_controllability(m).strip;
  const auto maxdoa = make_control_law(m, spec_of("maxdoa"));
  const auto lqr = make_control_law(m, spec_of("lqr"));
  const BasinGrid g = BasinGrid::around(strip, 21, 21);
  const DomainMap domain = compute_domain(m, {maxdoa.get(), lqr.get()}, strip, g);
  const BasinMap basin = compute_basin(m, *lqr, strip, g);
  EXPECT_EQ(domain_coverage(basin, domain), double(basin.success) / domain.recoverable);
  EXPECT_GE(domain.recoverable, basin.success);
  // The nonlinear domain is not the strip: gravity's sin φ < φ lets some states beyond it be caught.
  EXPECT_GT(domain.recoverable - domain.inside_and_recoverable, 0);
  EXPECT_GT(domain.inside_and_recoverable, 0.9 * domain.inside_strip);
}

TEST(Envelope, TheSupervisorLetsEveryRecoveryFromNearTheEdgeThrough) {
  // The supervisor latches SAFE_STOP beyond margin_safe_stop unless full voltage brings the
  // state back on the nonlinear model. A state maxdoa recovers must never be stopped on the
  // way: checked at every sample of the 1 kHz loop from every success of a grid that starts
  // within 10 % of the strip's edge or beyond it.
  const auto cfg = config::load_config(SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml");
  const SegwayModel m(cfg.plant);
  const auto law = make_control_law(m, cfg.controller);
  const auto strip = *analyze_controllability(m).strip;
  const RecoveryTest test{.horizon = cfg.supervisor.recovery_horizon_ms * 1e-3};
  const BasinMap map = compute_basin(m, *law, strip, BasinGrid::around(strip, 41, 41));
  Simulator sim(m, {.rtol = 1e-8, .atol = 1e-10});
  int near_edge = 0, beyond = 0, stopped = 0;
  double worst = 0;
  for (const auto& p : map.points) {
    const Vector6 x0 = start_state(p);
    if (p.result != BasinResult::kSuccess || strip.margin(x0) < 0.9) continue;
    ++near_edge;
    sim.reset(0.0, x0);
    run_sampled_loop(sim, *law, cfg.loop.period_us * 1e-6, 3000, true, [&](const LoopSample& s) {
      const double margin = strip.margin(s.x);
      worst = std::max(worst, margin);
      if (margin < cfg.supervisor.margin_safe_stop) return;
      ++beyond;
      if (!recovers_under_full_voltage(m, strip, s.x, test)) ++stopped;
    });
  }
  EXPECT_GT(near_edge, 20);
  EXPECT_GT(beyond, 0) << "some recoveries leave the linear strip, so the envelope is needed";
  EXPECT_EQ(stopped, 0) << "samples of recovering trajectories the supervisor would have stopped";
  std::printf("%d near-edge starts recovered; largest margin on the way %.4f; %d samples beyond the strip, %d "
              "judged unrecoverable\n", near_edge, worst, beyond, stopped);
}

TEST(Envelope, StatesThatFallAreStillStopped) {
  // Every grid point beyond the strip that no law and no bang-then-finish history recovers
  // must be judged unrecoverable, so SAFE_STOP still comes for a real fall.
  const SegwayModel m{SegwayParams{}};
  const auto strip = *analyze_controllability(m).strip;
  const auto maxdoa = make_control_law(m, spec_of("maxdoa"));
  const DomainMap domain = compute_domain(m, {maxdoa.get()}, strip, BasinGrid::around(strip, 21, 21));
  int outside_lost = 0, let_through = 0;
  for (const auto& p : domain.points) {
    if (p.inside_strip || p.result == BasinResult::kSuccess) continue;
    ++outside_lost;
    let_through += recovers_under_full_voltage(m, strip, start_state(p));
  }
  EXPECT_GT(outside_lost, 100);
  EXPECT_EQ(let_through, 0);
  EXPECT_FALSE(recovers_under_full_voltage(m, strip, test::lean(40 * M_PI / 180)));  // the integration test's SAFE_STOP state
}

namespace {
/// The supervisor's judgement of `plant` under `law` (designed on another model, or the same),
/// at every 1 kHz sample, by an envelope that knows only `model` and the uncertainty: on the
/// grid's near-edge recoveries, the samples beyond margin_safe_stop it would have stopped; on
/// the grid's starts that fall, whether it stopped each before the fall.
struct EnvelopeCount {
  int near_edge = 0, beyond = 0, stopped = 0;  ///< recovering trajectories
  int falls = 0, caught_before_fall = 0;         ///< falling trajectories
  double worst = 0, least_lead_s = INFINITY;    ///< largest margin on a recovery; least time from SAFE_STOP to a fall
};
/// The same with the supervisor's judgement `recovers(x)` and the region its margin is of.
template <class Recovers>
EnvelopeCount judge_with(const ControllabilityRegion& region, const SegwayModel& plant, const ControlLaw& law, int n,
                         Recovers&& recovers_fn, int max_falls = 40) {
  const auto cfg = config::load_config(SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml");
  const BasinMap map = compute_basin(plant, law, region, BasinGrid::around(region, n, n));
  int all_falls = 0;
  for (const auto& p : map.points) all_falls += p.result == BasinResult::kFell;
  const int every = std::max(1, all_falls / max_falls);  // an even sample of the falls
  Simulator sim(plant, {.rtol = 1e-8, .atol = 1e-10});
  const double u0 = plant.params().motor.u0;
  EnvelopeCount c;
  int fall_index = 0;
  for (const auto& p : map.points) {
    const Vector6 x0 = start_state(p);
    const bool recovers = p.result == BasinResult::kSuccess;
    if (recovers && region.margin(x0) < 0.9) continue;
    if (!recovers && (p.result != BasinResult::kFell || fall_index++ % every)) continue;
    recovers ? ++c.near_edge : ++c.falls;
    sim.reset(0.0, x0);
    double stopped_at = -1;
    // The 1 kHz loop; the supervisor looks every 10 ms, as its status loop does.
    for (int k = 0; k < 20000; ++k) {
      const Vector6& x = sim.state();
      if (std::abs(x[kPhi1]) > M_PI / 2 || std::abs(x[kPhi2]) > M_PI / 2) {
        if (!recovers && stopped_at >= 0) {
          ++c.caught_before_fall;
          c.least_lead_s = std::min(c.least_lead_s, sim.time() - stopped_at);
        }
        break;
      }
      if (recovers && k >= 3000) break;
      if (k % 10 == 0 && stopped_at < 0) {
        const double margin = region.margin(x);
        if (recovers) c.worst = std::max(c.worst, margin);
        if (margin >= cfg.supervisor.margin_safe_stop) {
          if (recovers) ++c.beyond;
          if (!recovers_fn(x)) {
            if (recovers) ++c.stopped;
            else stopped_at = sim.time();
          }
        }
      }
      if (sim.step(saturate(law.voltage(x), u0), 1e-3) != StepStatus::kOk) break;
    }
  }
  return c;
}

EnvelopeCount judge(const SegwayModel& model, const SegwayModel& plant, const ControlLaw& law, int n, double uncertainty,
                    int max_falls = 40) {
  const auto cfg = config::load_config(SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml");
  const ControllabilityRegion region = *analyze_controllability(model).region;
  const RecoveryEnvelope envelope(model, region, {.horizon = cfg.supervisor.recovery_horizon_ms * 1e-3}, uncertainty);
  return judge_with(region, plant, law, n, [&](const Vector6& x) { return envelope.recovers(x); }, max_falls);
}

void report(const char* what, const EnvelopeCount& c) {
  std::printf("%s: %d near-edge recoveries (largest margin %.4f, %d samples beyond, %d stopped); %d falls, %d stopped "
              "before the fall (least lead %.3f s)\n",
              what, c.near_edge, c.worst, c.beyond, c.stopped, c.falls, c.caught_before_fall, c.least_lead_s);
}
}  // namespace

TEST(Envelope, TheRegionsOverloadIsTheStripsWithOneMode) {
  const SegwayModel m{SegwayParams{}};
  const auto ca = analyze_controllability(m);
  const BasinGrid g = BasinGrid::around(*ca.strip, 21, 21);
  int judged = 0;
  for (int i = 0; i < g.n_phi1; ++i)
    for (int j = 0; j < g.n_omega1; ++j) {
      const Vector6 x = test::lean(g.phi1_min + (g.phi1_max - g.phi1_min) * i / (g.n_phi1 - 1),
                                   g.omega1_min + (g.omega1_max - g.omega1_min) * j / (g.n_omega1 - 1));
      ASSERT_EQ(recovers_under_full_voltage(m, *ca.region, x), recovers_under_full_voltage(m, *ca.strip, x)) << x.transpose();
      ++judged;
    }
  EXPECT_EQ(judged, 441);
}

TEST(Envelope, WithTwoUnstableModesTheSupervisorLetsRecoveriesThroughAndStopsEveryFallBeforeIt) {
  // A rider of 80 kg: two unstable modes, the region (not a strip), maxdoa's two-mode form.
  const SegwayModel m({.m2 = 80});
  ASSERT_EQ(analyze_controllability(m).unstable_count, 2);
  const auto law = make_control_law(m, spec_of("maxdoa"));
  const EnvelopeCount c = judge(m, m, *law, 31, 0.0);
  report("m2 = 80", c);
  EXPECT_GE(c.least_lead_s, 0.0);
  EXPECT_GT(c.near_edge, 5);
  EXPECT_EQ(c.stopped, 0) << "samples of recovering trajectories the supervisor would have stopped";
  EXPECT_GT(c.falls, 20);
  EXPECT_EQ(c.caught_before_fall, c.falls) << "falls the supervisor did not stop before the link passed horizontal";
}

TEST(Envelope, UnderMismatchTheSupervisorLetsThePlantsRecoveriesThroughAndStopsEveryFallBeforeIt) {
  // The supervisor knows the config's model and supervisor.model_uncertainty (0.05); the plant
  // is a corner of the ±5 % box (m2, c0, b0, c_u, c_v, m1, l: segway-analysis robustness), the
  // law the model's. The model alone would stop recoveries of corners 0 and 105 (619 and 3306
  // samples at 1 kHz); its uncertainty corners let every one through.
  const SegwayModel model{SegwayParams{}};
  const auto law = make_control_law(model, spec_of("maxdoa"));
  const auto& box = default_box_parameters();
  const double uncertainty = config::SupervisorConfig{}.model_uncertainty;
  for (int corner : {0, 105, 117, 127}) {  // all low, the worst closed loop, the worst basin, all high
    const EnvelopeCount c = judge(model, SegwayModel(box_corner(SegwayParams{}, box, 0.05, corner)), *law, 25, uncertainty);
    report(("corner " + std::to_string(corner)).c_str(), c);
    EXPECT_EQ(c.stopped, 0) << "corner " << corner << ": recovering samples the supervisor would have stopped";
    EXPECT_GT(c.falls, 20) << "corner " << corner;
    EXPECT_EQ(c.caught_before_fall, c.falls) << "corner " << corner << ": falls not stopped before the link passed horizontal";
  }
  // Without the uncertainty, the model alone stops recoveries of the plant: the case for it.
  EXPECT_GT(judge(model, SegwayModel(box_corner(SegwayParams{}, box, 0.05, 0)), *law, 25, 0.0, 1).stopped, 0);
}

TEST(Envelope, ForTheEstimatedRiderTheSupervisorLetsThatRidersRecoveriesThroughAndStopsEveryFallBeforeIt) {
  // controller.rider.online with the config's 50 kg: the supervisor's envelope for the rider the
  // controller estimates (control/rider_envelope.h). Each plant is the estimated rider, driven
  // by the scheduled law for it; the supervisor looks every 10 ms with that rider's region and
  // recovery models. (At 100 and 120 kg the law's basin reaches the region's edge at few grid
  // points: issue 13's coverage.)
  const auto cfg = config::load_config(SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml");
  ControllerSpec spec = cfg.controller;
  spec.rider.online = true;
  const RecoveryTest test{.horizon = cfg.supervisor.recovery_horizon_ms * 1e-3};
  const RiderEnvelope envelope(cfg.plant, spec.rider, test, cfg.supervisor.model_uncertainty);
  int near_edge = 0;
  for (const double m2 : {60.0, 100.0, 120.0}) {
    SegwayParams p = cfg.plant;
    p.m2 = m2;
    const SegwayModel plant(p);
    ScheduledLaw law(cfg.plant, spec, spec.rider);
    law.set_rider(m2);
    const ControllabilityRegion& region = envelope.envelope(envelope.nearest(m2)).region();
    const EnvelopeCount c = judge_with(region, plant, law, 25, [&](const Vector6& x) { return envelope.recovers(x, m2); });
    report(("rider " + std::to_string(int(m2)) + " kg").c_str(), c);
    near_edge += c.near_edge;
    EXPECT_EQ(c.stopped, 0) << m2 << " kg: recovering samples the supervisor would have stopped";
    EXPECT_GT(c.falls, 20) << m2;
    EXPECT_EQ(c.caught_before_fall, c.falls) << m2 << " kg: falls not stopped before a link passed horizontal";
  }
  EXPECT_GT(near_edge, 5);
  // A 15° lean at rest is well inside the configured rider's strip, and lost with 120 kg on board.
  const Vector6 x = test::lean(15 * kRadPerDeg);
  const auto configured = analyze_controllability(SegwayModel(cfg.plant));
  EXPECT_LT(configured.region->margin(x), 0.7);
  EXPECT_GT(envelope.margin(x, 120), 1.0);
  EXPECT_FALSE(envelope.recovers(x, 120));
  EXPECT_EQ(envelope.grid().front(), spec.rider.m2_min);
  EXPECT_EQ(envelope.grid().back(), spec.rider.m2_max);
  EXPECT_EQ(envelope.grid()[envelope.nearest(1e6)], spec.rider.m2_max) << "beyond the range: its end";
}
