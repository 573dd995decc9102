// The rider online: the recursive fit of m2 from states and voltages, the law scheduled over
// the rider range, and both together in the sampled loop against a plant whose rider is not
// the configured one (40 ... 120 kg), and a rider who steps on mid-run.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

#include "alloc_counter.h"
#include "control/law_factory.h"
#include "config/config.h"
#include "control/rider.h"
#include "control/rider_envelope.h"
#include "control/two_mode_law.h"
#include "analysis/controllability.h"
#include "analysis/linearization.h"
#include "hardware/board_model.h"
#include "hardware/sensor_bridge.h"
#include "sim/simulator.h"
#include "states.h"
#include "studies/plant_study.h"

using namespace segway;

namespace {
constexpr double kPeriod = 1e-3;

SegwayParams rider(double m2) { return {.m2 = m2}; }

struct LoopRun {
  double final_phi1_deg = NAN, final_phi2_deg = NAN, max_phi1_deg = 0;
  double estimate_at_5s = NAN, final_estimate = NAN;
  double first_within_5pct_s = NAN;  ///< from the start (or the step) on
  bool fell = false;
};

/// The 1 kHz sampled loop: the controller configured for the paper's rider (50 kg), the plant
/// with `truth` (and from `step_t` on `truth_after`). online: estimate and schedule; else the
/// fixed nominal law.
LoopRun run_loop(double truth, bool online, double seconds = 10.0, double step_t = INFINITY, double truth_after = NAN) {
  const SegwayParams nominal;
  const ControllerSpec spec;
  const RiderSpec rs;
  ScheduledLaw scheduled(nominal, spec, rs);
  const auto fixed = make_control_law(SegwayModel(nominal), spec);
  RiderEstimator est(nominal, rs);
  const SegwayModel plant(rider(truth));
  const SegwayModel plant_after(rider(std::isfinite(truth_after) ? truth_after : truth));
  Simulator sim(plant, {}), sim_after(plant_after, {});
  Simulator* s = &sim;
  sim.reset(0.0, test::lean(5.0 * kRadPerDeg));
  LoopRun r;
  const long steps = std::lround(seconds / kPeriod);
  double target = truth;
  double since = 0.0;
  for (long k = 0; k < steps; ++k) {
    const double t = k * kPeriod;
    if (t >= step_t && s == &sim) {
      sim_after.reset(sim.time(), sim.state());
      s = &sim_after;
      target = truth_after;
      since = t;
      r.first_within_5pct_s = NAN;
    }
    const Vector6 x = s->state();
    const double u = saturate(online ? scheduled.voltage(x) : fixed->voltage(x), nominal.motor.u0);
    if (s->step(u, kPeriod) != StepStatus::kOk) {
      r.fell = true;
      return r;
    }
    const Vector6 x1 = s->state();
    if (online) {
      est.update(x, x1, u, kPeriod);
      scheduled.set_rider(est.estimate());
    }
    r.max_phi1_deg = std::max(r.max_phi1_deg, std::abs(x1[kPhi1]) / kRadPerDeg);
    if (std::abs(x1[kPhi1]) > 1.4 || std::abs(x1[kPhi2]) > 1.4) {
      r.fell = true;
      return r;
    }
    const bool within = std::abs(est.estimate() - target) < 0.05 * target;
    if (within && std::isnan(r.first_within_5pct_s)) r.first_within_5pct_s = t - since;
    if (!within) r.first_within_5pct_s = NAN;
    if (std::abs(t - (since + 5.0)) < 0.5 * kPeriod) r.estimate_at_5s = est.estimate();
  }
  r.final_phi1_deg = s->state()[kPhi1] / kRadPerDeg;
  r.final_phi2_deg = s->state()[kPhi2] / kRadPerDeg;
  r.final_estimate = est.estimate();
  return r;
}
}  // namespace

TEST(Rider, TheFitRecoversTheRiderFromAnExcitedTrajectoryExactly) {
  // Open loop, a voltage that moves everything: the fit of noise-free samples is the truth.
  for (const double truth : {40.0, 50.0, 80.0, 120.0}) {
    const SegwayModel plant(rider(truth));
    Simulator sim(plant, {});
    sim.reset(0.0, test::lean(0.05));
    RiderEstimator est(SegwayParams{}, RiderSpec{});
    for (int k = 0; k < 300; ++k) {
      const double u = 5.0 * std::sin(0.05 * k);
      const Vector6 x = sim.state();
      ASSERT_EQ(sim.step(u, kPeriod), StepStatus::kOk);
      est.update(x, sim.state(), u, kPeriod);
    }
    EXPECT_NEAR(est.fit(), truth, 0.01 * truth) << "the least-squares fit";
    EXPECT_GT(est.information(), RiderSpec{}.min_information);
  }
}

TEST(Rider, AtRestTheDataSaysNothingAndTheEstimateStays) {
  RiderEstimator est(SegwayParams{}, RiderSpec{});
  const Vector6 upright = Vector6::Zero();
  for (int k = 0; k < 2000; ++k) est.update(upright, upright, 0.0, kPeriod);
  EXPECT_EQ(est.estimate(), 50.0);
  EXPECT_TRUE(std::isnan(est.fit()));
  EXPECT_FALSE(est.converged());
  est.update(upright, test::lean(NAN), 0.0, kPeriod);
  est.update(upright, upright, 0.0, -1.0);
  EXPECT_EQ(est.updates(), 2000u) << "a non-finite state or dt <= 0 is skipped";
}

TEST(Rider, TheScheduleUsesMaxdoaForOneUnstableModeAndItsTwoModeFormForTwo) {
  ScheduledLaw law(SegwayParams{}, ControllerSpec{}, RiderSpec{});
  ASSERT_EQ(law.grid().front(), 35.0);
  ASSERT_EQ(law.grid().back(), 125.0);
  for (std::size_t i = 0; i < law.grid().size(); ++i)
    EXPECT_EQ(law.families()[i], law.grid()[i] < 57.5 ? "maxdoa" : "maxdoa-2") << law.grid()[i];
  // At a grid point the scheduled law is that point's law; in between a blend, continuous.
  law.set_rider(50.0);
  const auto nominal = make_control_law(SegwayModel(SegwayParams{}), ControllerSpec{});
  Vector6 x = Vector6::Zero();
  x[kPhi1] = 0.02;
  x[kOmega0] = 0.3;
  EXPECT_DOUBLE_EQ(law.voltage(x), nominal->voltage(x));
  // Between two grid points the voltage is the straight blend of theirs: continuous in the
  // rider, never outside the two.
  for (std::size_t i = 0; i + 1 < law.grid().size(); ++i) {
    law.set_rider(law.grid()[i]);
    const double u_lo = law.voltage(x);
    law.set_rider(law.grid()[i + 1]);
    const double u_hi = law.voltage(x);
    for (const double a : {0.25, 0.5, 0.75}) {
      law.set_rider(law.grid()[i] + a * (law.grid()[i + 1] - law.grid()[i]));
      EXPECT_NEAR(law.voltage(x), (1 - a) * u_lo + a * u_hi, 1e-9) << law.grid()[i] << " + " << a;
    }
  }
  law.set_rider(1000.0);
  EXPECT_EQ(law.rider(), 125.0) << "clamped to the range";
}

TEST(Rider, TheEstimateAndTheScheduledLawAllocateNothing) {
  ScheduledLaw law(SegwayParams{}, ControllerSpec{}, RiderSpec{});
  RiderEstimator est(SegwayParams{}, RiderSpec{});
  const Vector6 a = test::lean(0.03), b = test::lean(0.031, 0.5);
  test::AllocationCounter guard;
  double sum = 0;
  for (int k = 0; k < 1000; ++k) {
    est.update(a, b, 3.0, kPeriod);
    law.set_rider(est.estimate());
    sum += law.voltage(b);
  }
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_TRUE(std::isfinite(sum));
}

TEST(Rider, TheKalmanFilterAndItsLawAllocateNothing) {
  RiderOnline online(SegwayParams{}, {.rider = {.online = true, .estimator = "ekf"}});
  Vector6 x = test::lean(0.03);
  online.voltage(x, 0.0, 0, 0.0);  // the first state starts the filter
  test::AllocationCounter guard;
  double sum = 0;
  for (int k = 1; k <= 1000; ++k) {
    x[kPhi1] += 1e-5;
    x[kOmega1] = 0.01;
    sum += online.voltage(x, k * kPeriod, static_cast<std::uint64_t>(k), 3.0);
  }
  online.voltage(x, 2.0, 5000, 3.0);  // a lost state: the filter restarts at it
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_TRUE(std::isfinite(sum));
  EXPECT_TRUE(std::isfinite(online.estimate_kg()));
}

TEST(Rider, WithoutTheEstimateTheNominalLawCannotHoldAHeavierRider) {
  // The finding, as the baseline the online law is measured against.
  const LoopRun r = run_loop(60.0, false);
  ASSERT_FALSE(r.fell);
  EXPECT_GT(std::abs(r.final_phi1_deg), 5.0) << "it settles leaning";
}

TEST(Rider, EveryRiderFrom40To120KgIsHeldUprightAndEstimatedWithin5PercentIn5s) {
  for (const double truth : {40.0, 60.0, 80.0, 100.0, 120.0}) {
    const LoopRun r = run_loop(truth, true);
    std::printf("rider %.0f kg: final phi1 %.3f deg, phi2 %.3f deg, max |phi1| %.2f deg, estimate %.2f kg at 5 s, "
                "%.2f kg at the end, within 5 %% after %.2f s\n",
                truth, r.final_phi1_deg, r.final_phi2_deg, r.max_phi1_deg, r.estimate_at_5s, r.final_estimate,
                r.first_within_5pct_s);
    ASSERT_FALSE(r.fell) << truth;
    EXPECT_LT(std::abs(r.final_phi1_deg), 0.5) << truth;
    EXPECT_LT(std::abs(r.final_phi2_deg), 0.5) << truth;
    EXPECT_LE(r.first_within_5pct_s, 5.0) << truth;
    EXPECT_NEAR(r.final_estimate, truth, 0.05 * truth) << truth;
  }
}

TEST(Rider, ARiderSteppingOnMidRunIsCaught) {
  // 50 kg, then 80 kg from t = 4 s, the law configured for 50.
  const LoopRun r = run_loop(50.0, true, 12.0, 4.0, 80.0);
  std::printf("rider step 50 -> 80 kg at 4 s: final phi1 %.3f deg, max |phi1| %.2f deg, estimate %.2f kg, within 5 %% "
              "%.2f s after the step\n",
              r.final_phi1_deg, r.max_phi1_deg, r.final_estimate, r.first_within_5pct_s);
  ASSERT_FALSE(r.fell);
  EXPECT_LT(std::abs(r.final_phi1_deg), 0.5);
  EXPECT_NEAR(r.final_estimate, 80.0, 4.0);
  EXPECT_LE(r.first_within_5pct_s, 5.0);
}

namespace {
/// The supervisor beside the sampled loop of RiderOnline (the controller configured for 50 kg,
/// the plant `truth`, from φ1 = `phi1_deg`): every 10 ms, once the estimate has converged, the
/// margin against the estimated rider's region and, beyond margin_safe_stop, its envelope's
/// judgement; beside it, the configured rider's margin and envelope.
struct Supervised {
  int judged = 0, beyond = 0, stopped = 0;
  double max_margin = 0, configured_max_margin = 0;
  double stopped_at = NAN, fell_at = NAN;  ///< the first SAFE_STOP; a link past horizontal
  double configured_stopped_at = NAN;      ///< the configured rider's envelope's first SAFE_STOP
};
Supervised supervise(double truth, double phi1_deg, double seconds) {
  const SegwayParams nominal;
  const ControllerSpec spec{.rider = {.online = true}};
  const config::SupervisorConfig sup;
  const RecoveryTest test{.horizon = sup.recovery_horizon_ms * 1e-3};
  RiderOnline online(nominal, spec);
  const RiderEnvelope envelope(nominal, spec.rider, test, sup.model_uncertainty);
  const SegwayModel model(nominal);
  const ControllabilityRegion configured = *analyze_controllability(model).region;
  const RecoveryEnvelope configured_envelope(model, configured, test, sup.model_uncertainty);
  const SegwayModel plant(rider(truth));  // the simulator keeps a reference
  Simulator sim(plant, {});
  sim.reset(0.0, test::lean(phi1_deg * kRadPerDeg));
  Supervised r;
  double applied = 0;
  for (long k = 0; k < std::lround(seconds / kPeriod); ++k) {
    const Vector6 x = sim.state();
    if (std::abs(x[kPhi1]) > M_PI / 2 || std::abs(x[kPhi2]) > M_PI / 2) {
      r.fell_at = sim.time();
      break;
    }
    const double u = saturate(online.voltage(x, sim.time(), static_cast<std::uint64_t>(k), applied), nominal.motor.u0);
    if (k % 10 == 0) {
      const double cm = configured.margin(x);
      r.configured_max_margin = std::max(r.configured_max_margin, cm);
      if (cm >= sup.margin_safe_stop && std::isnan(r.configured_stopped_at) && !configured_envelope.recovers(x))
        r.configured_stopped_at = sim.time();
      if (online.status() != RiderOnline::Status::kConverging) {
        const double m2 = online.estimate_kg();
        const double margin = envelope.margin(x, m2);
        ++r.judged;
        r.max_margin = std::max(r.max_margin, margin);
        if (margin >= sup.margin_safe_stop) {
          ++r.beyond;
          if (!envelope.recovers(x, m2)) {
            ++r.stopped;
            if (std::isnan(r.stopped_at)) r.stopped_at = sim.time();
          }
        }
      }
    }
    if (sim.step(u, kPeriod) != StepStatus::kOk) break;
    applied = u;
  }
  return r;
}
}  // namespace

TEST(Rider, TheSupervisorJudgesTheEstimatedRidersRegionAndLetsEveryHeldRiderThrough) {
  // What the supervisor does with controller.rider.online (control/rider_envelope.h): once the
  // estimate has converged, the margin is the estimated rider's region's, and beyond it the
  // state is recoverable when full voltage brings it back on that rider's models. The riders
  // the loop holds (5° starts) must never be stopped on the way.
  for (const double truth : {40.0, 60.0, 80.0, 100.0, 120.0}) {
    const Supervised r = supervise(truth, 5.0, 6.0);
    std::printf("rider %.0f kg from 5 deg: %d judged, max margin %.3f (the configured rider's %.3f), %d beyond, %d "
                "stopped\n",
                truth, r.judged, r.max_margin, r.configured_max_margin, r.beyond, r.stopped);
    EXPECT_TRUE(std::isnan(r.fell_at)) << truth;
    EXPECT_GT(r.judged, 100) << truth << ": the estimate converged and the rider's region was used";
    EXPECT_EQ(r.stopped, 0) << truth << " kg: states of a held rider the supervisor would have stopped";
  }
}

TEST(Rider, TheSupervisorStopsAHeavyRiderItsLawCannotHoldLongBeforeTheConfiguredRidersEnvelopeWould) {
  // 120 kg from φ1 = 12°: beyond that rider's limit angle (10.3°), well inside the 50 kg strip.
  const Supervised r = supervise(120.0, 12.0, 6.0);
  std::printf("rider 120 kg from 12 deg: fell at %.3f s; SAFE_STOP at %.3f s with the estimated rider's envelope, at "
              "%.3f s with the configured rider's; max margin %.3f (the configured rider's %.3f)\n",
              r.fell_at, r.stopped_at, r.configured_stopped_at, r.max_margin, r.configured_max_margin);
  ASSERT_FALSE(std::isnan(r.fell_at)) << "the scheduled law does not hold it";
  ASSERT_FALSE(std::isnan(r.stopped_at)) << "the supervisor never stopped it";
  EXPECT_LT(r.stopped_at, r.fell_at - 0.5) << "SAFE_STOP at least 0.5 s before a link passed horizontal";
  EXPECT_LT(r.stopped_at, r.configured_stopped_at - 0.3) << "the configured rider's envelope stops it later";
}

TEST(TwoModeLaw, MovesOnlyTheTwoUnstableEigenvaluesAndTheWheelsZero) {
  for (const double m2 : {60.0, 80.0, 100.0}) {
    const SegwayModel model(rider(m2));
    const LinearModel lin = linearize(model);
    const MaxDoaSpec spec;
    const TwoModeLaw law(lin, 24.0, spec, false);
    const Eigen::VectorXcd open = lin.A.eigenvalues();
    const Eigen::VectorXcd closed = (lin.A - lin.B * law.linear_gain()).eigenvalues();
    std::vector<std::complex<double>> want;
    for (const auto& l : open)
      if (l.real() < -1e-9) want.push_back(l);  // the four stable ones stay
    want.insert(want.end(), {-spec.unstable_rate, -0.5 * spec.unstable_rate, -spec.wheel_rate});
    ASSERT_EQ(want.size(), 6u) << m2 << ": two unstable, one zero, three stable";
    for (const auto& w : want) EXPECT_LT(test::nearest(closed, w), 1e-6 * (1 + std::abs(w))) << m2 << ": " << w;
  }
  EXPECT_THROW(TwoModeLaw(linearize(SegwayModel(SegwayParams{})), 24.0, MaxDoaSpec{}, true), std::domain_error)
      << "the paper's plant has one unstable mode";
}

// Far from upright the two-mode law catches with κ·βᵀX⁻¹ (Hu, Lin & Qiu): its slower closed-loop
// eigenvalue is at −catch_rate, and in the linear model it brings back states at 0.8 of the
// null-controllable region in every direction, where the placed gain alone (saturated) brings
// back 18 to 24 of the 48 (measured when this case was written).
TEST(TwoModeLaw, FarFromUprightItCatchesTheLinearModelFromFourFifthsOfTheRegion) {
  for (const double m2 : {80.0, 100.0, 120.0}) {
    const SegwayModel model(rider(m2));
    const LinearModel lin = linearize(model);
    const MaxDoaSpec spec;
    const TwoModeLaw law(lin, 24.0, spec, true);
    const ControllabilityRegion region = *analyze_controllability(model).region;
    Eigen::Matrix<double, 2, 6> E;
    E << region.e1.transpose(), region.e2.transpose();
    // The catching gain's own 2×2 loop: z' = (Λ − β·κβᵀX⁻¹) z, its slower eigenvalue at −σ.
    const Eigen::Matrix2d Lambda = region.plane->Lambda();
    const Eigen::Vector2d beta = region.plane->b();
    const Eigen::Matrix2d far = Lambda - beta * (law.far_gain() * E.transpose() * (E * E.transpose()).inverse());
    const Eigen::Vector2cd ev = far.eigenvalues();
    const double slower = std::max(ev[0].real(), ev[1].real());
    EXPECT_NEAR(slower, -spec.catch_rate, 1e-6) << m2;
    EXPECT_GT(law.catch_gain(), 0.5) << m2;

    const auto& boundary = region.plane->boundary();
    const int directions = 48;
    int back = 0;
    for (int d = 0; d < directions; ++d) {
      const Eigen::Vector2d z = 0.8 * boundary[boundary.size() * std::size_t(d) / directions];
      Vector6 x = E.transpose() * (E * E.transpose()).ldlt().solve(z);  // E x = z, the least x
      for (int k = 0; k < 40000 && x.norm() > 1e-3 && x.norm() < 1e3; ++k) {
        const double u = law.voltage(x);  // held for the period, RK4 in four steps
        for (int s = 0; s < 4; ++s) {
          const double h = kPeriod / 4;
          const auto f = [&](const Vector6& y) -> Vector6 { return lin.A * y + lin.B * u; };
          const Vector6 k1 = f(x), k2 = f(x + h / 2 * k1), k3 = f(x + h / 2 * k2), k4 = f(x + h * k3);
          x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
        }
      }
      back += x.norm() <= 1e-3;
    }
    EXPECT_EQ(back, directions) << m2 << " kg: from 0.8 of the region's boundary in 40 s";
  }
}

namespace {
/// The controller's whole rider online (RiderOnline: estimator and scheduled law) in the 1 kHz
/// loop through the board's sensors: 8192/16384 counts per revolution, IMU noise of 0.5 mrad
/// and 2.5 mrad/s, the host's rate trackers; configured for 50 kg, the plant's rider `truth`,
/// from phi1 = 5 deg. The law and the estimator see what the bridge measures.
LoopRun sensed_rider_run(double truth, const std::string& estimator, double seconds = 8.0, double phi1_deg = 5.0) {
  RiderOnline online(SegwayParams{}, {.rider = {.online = true, .estimator = estimator}});
  const SegwayModel plant(rider(truth));
  Simulator sim(plant, {});
  sim.reset(0.0, test::lean(phi1_deg * kRadPerDeg));
  hw::BoardModel board({.imu_angle_noise_rad = 5e-4, .imu_rate_noise_rad_s = 2.5e-3}, 3);
  hw::SensorBridge bridge(board.info(1000), hw::BridgeConfig{});
  LoopRun r;
  double u = 0;
  const long steps = std::lround(seconds / kPeriod);
  for (long k = 0; k < steps; ++k) {
    const double t = k * kPeriod;
    const Vector6 seen = bridge.update(board.sense(sim.state(), static_cast<std::uint32_t>(k * 1000)));
    u = saturate(online.voltage(seen, t, static_cast<std::uint64_t>(k), u), 24.0);
    if (sim.step(u, kPeriod) != StepStatus::kOk || fallen(sim.state())) {
      r.fell = true;
      return r;
    }
    if (k == 5000) r.estimate_at_5s = online.estimate_kg();
  }
  r.final_phi1_deg = sim.state()[kPhi1] / kRadPerDeg;
  r.final_phi2_deg = sim.state()[kPhi2] / kRadPerDeg;
  r.final_estimate = online.estimate_kg();
  return r;
}
}  // namespace

TEST(Rider, TheKalmanFilterFollowsTheRiderThroughTheBoardsSensors) {
  // Configured for 50 kg. The least-squares fit takes the difference of two sampled rates, which
  // the trackers' lag and the encoders' steps corrupt: through sensors it ends on its range's
  // floor. The filter reads the measured channels only, and the law answers its state.
  for (const double truth : {40.0, 60.0, 80.0}) {
    const LoopRun e = sensed_rider_run(truth, "ekf");
    const LoopRun f = sensed_rider_run(truth, "fit");
    std::printf("rider %5.1f kg through sensors: ekf estimate at 5 s %.2f kg, final %.2f kg, final phi1 %.3f phi2 %.3f "
                "deg%s; fit: %s estimate %.2f kg\n",
                truth, e.estimate_at_5s, e.final_estimate, e.final_phi1_deg, e.final_phi2_deg, e.fell ? " FELL" : "",
                f.fell ? "fell," : "held,", f.final_estimate);
    ASSERT_FALSE(e.fell) << truth;
    EXPECT_NEAR(e.estimate_at_5s, truth, 0.05 * truth) << truth;
    EXPECT_NEAR(e.final_estimate, truth, 0.05 * truth) << truth;
    if (truth < 70) {  // at 80 kg it holds, still swinging a few degrees after 8 s (docs/controllers.md)
      EXPECT_LT(std::abs(e.final_phi1_deg), 0.5) << truth;
      EXPECT_LT(std::abs(e.final_phi2_deg), 0.5) << truth;
      EXPECT_FALSE(std::abs(f.final_estimate - truth) < 0.1 * truth) << "the fit through sensors now works: say so";
    }
  }
}

// Issue 13's target at 60 kg, where the second mode is barely unstable (0.58 1/s): maxdoa's
// basin holds at least 0.95 of the nonlinear domain's estimate, on the rider study's grid and
// horizon (25×25, 40 s; docs/paper-reproduction.md, "The horizon"), and the slowest catch is
// inside the horizon. (1.000 of it today; 0.851 at the former 20 s, which undercounted the
// domain as well.) Slow: with the studies (unit-pure-slow).
TEST(RiderStudy, At60KgMaxdoasBasinHoldsNineteenTwentiethsOfTheDomainWithinTheStudysHorizon) {
  const SegwayModel model{rider(60.0)};
  const ControllerSpec spec{.law = "maxdoa", .saturate = true};  // the shipped design
  const auto grid_of = [](const ControllabilityRegion& region) {
    BasinGrid g = BasinGrid::around(region, 25, 25);
    g.horizon = 40.0;
    return g;
  };
  const PlantStudy st = study_plant(model, spec, grid_of, {{"maxdoa", spec}});
  ASSERT_EQ(st.region.modes, 2);
  ASSERT_EQ(st.rows.size(), 1u);
  const StudyRow& row = st.rows.front();
  ASSERT_FALSE(row.refused) << row.why;
  EXPECT_GT(st.domain.recoverable, 300);  // 325 at 40 s; 281 at 20 s
  EXPECT_GE(row.coverage_domain, 0.95);
  EXPECT_GT(row.slowest_catch, 20.0);  // what 20 s missed
  EXPECT_LT(row.slowest_catch, 40.0);
}
