// Steady motions and driving (model/steady_motion.h, control/drive.h): the physics, the region
// seen from a moving segway, the reference motion, and the basin about a steady motion.
#include <gtest/gtest.h>

#include <cmath>

#include "studies/basin.h"
#include "analysis/controllability.h"
#include "analysis/envelope.h"
#include "control/drive.h"
#include "control/law_factory.h"
#include "model/steady_motion.h"
#include "states.h"

using namespace segway;

TEST(SteadyMotion, TheVoltageCancelsTheBackEmfAndTheMotionIsAnExactSolution) {
  const SegwayParams p{};
  const SegwayModel m(p);
  const SteadyMotion s = steady_motion(p, 1.0);
  EXPECT_DOUBLE_EQ(s.wheel_rate, -5.0);      // x_O = −R φ0, R = 0.2 m
  EXPECT_DOUBLE_EQ(s.bias_voltage, 10.0);    // −c_v ω0*/c_u = 4·5/2
  EXPECT_NEAR(max_steady_speed(p), 2.4, 1e-12);
  EXPECT_DOUBLE_EQ(m.motor_torque(s.bias_voltage, s.state().tail<3>()), 0.0);
  const Vector6 dx = m.derivative(s.state(3.0), s.bias_voltage);
  EXPECT_DOUBLE_EQ(dx[kPhi0], s.wheel_rate);
  for (int i = 1; i < 6; ++i) EXPECT_EQ(dx[i], 0.0) << i;
  EXPECT_THROW(steady_motion(p, NAN), std::invalid_argument);
}

TEST(SteadyMotion, TheDeviationObeysTheModelAtRestWithTheVoltageLessTheBias) {
  // x̃ = x − x*(t) and ũ = u − u*: the same nonlinear right-hand side, not an approximation.
  const SegwayParams p{};
  const SegwayModel m(p);
  for (double v : {-2.0, -0.7, 0.3, 1.0, 2.3}) {
    const SteadyMotion s = steady_motion(p, v);
    const Vector6 dev = (Vector6() << 0.3, 0.25, -0.4, 1.5, -0.8, 2.0).finished();
    for (double u_dev : {-20.0, 0.0, 7.5}) {
      Vector6 moving = m.derivative(s.state(1.7) + dev, s.bias_voltage + u_dev);
      moving[kPhi0] -= s.wheel_rate;  // d/dt of x*(t)
      const Vector6 rest = m.derivative(dev, u_dev);
      EXPECT_LT((moving - rest).cwiseAbs().maxCoeff(), 1e-12) << v << " " << u_dev;
    }
  }
}

TEST(SteadyMotion, TheStripSeenFromAMovingSegwayIsAsymmetricAsTheBoundsMinusTheBias) {
  // Direct computation: z' = λ1 z + β ũ with ũ ∈ [−u0 − u*, u0 − u*] holds z at 0 from
  // z ∈ (−β(u0 − u*)/λ1, β(u0 + u*)/λ1); on the φ1 axis the limit angles are (u0 ∓ u*)/u0·φ1⁰.
  const SegwayParams p{};
  const SegwayModel m(p);
  const auto ca = analyze_controllability(m);
  const ControllabilityStrip& strip = *ca.strip;
  const double u0 = p.motor.u0;
  for (double v : {0.0, 0.5, 1.0, 2.0, -1.0}) {
    const SteadyMotion s = steady_motion(p, v);
    const SidedLimitAngles sides = sided_limit_angles(ca.region->seen_from(s));
    const double narrow = (u0 - std::abs(s.bias_voltage)) / u0 * strip.limit_angle;
    const double wide = (u0 + std::abs(s.bias_voltage)) / u0 * strip.limit_angle;
    EXPECT_NEAR(sides.narrow(), narrow, 1e-9) << v;
    EXPECT_NEAR(sides.wide(), wide, 1e-9) << v;
    // The margin of the deviation is the absolute state's.
    const Vector6 dev = test::lean(0.1);
    EXPECT_DOUBLE_EQ(ca.region->seen_from(s).margin(dev), strip.margin(s.state() + dev));
  }
  EXPECT_NEAR(sided_limit_angles(ca.region->seen_from(steady_motion(p, 1.0))).narrow() / kRadPerDeg, 16.41, 0.01);
  EXPECT_NEAR(sided_limit_angles(ca.region->seen_from(steady_motion(p, 2.0))).narrow() / kRadPerDeg, 4.69, 0.01);
  // At and beyond 2.4 m/s the steady motion itself is outside: nothing is held.
  EXPECT_EQ(sided_limit_angles(ca.region->seen_from(steady_motion(p, 2.5))).narrow(), 0.0);
  // The envelope: 0.8 × the speed where the narrow side is 10°: 0.8 · 2.4 · (1 − 10/28.13).
  const double limit = drive_speed_limit(*ca.region, p, DriveSpec{});
  EXPECT_NEAR(limit, 0.8 * 2.4 * (1 - 10 * kRadPerDeg / strip.limit_angle), 1e-6);
}

TEST(SteadyMotion, TwoUnstableModesNarrowWithSpeedToo) {
  const SegwayParams p{.m2 = 70};  // the joint no longer holds the rider up: two unstable modes
  const SegwayModel m(p);
  const auto ca = analyze_controllability(m);
  ASSERT_TRUE(ca.region);
  ASSERT_EQ(ca.region->modes, 2);
  const SidedLimitAngles rest = sided_limit_angles(ca.region->seen_from(steady_motion(p, 0.0)));
  EXPECT_NEAR(rest.positive, ca.region->limit_angle, 1e-9);
  EXPECT_NEAR(rest.negative, ca.region->limit_angle, 1e-9);
  double last = rest.narrow();
  for (double v : {0.4, 0.8, 1.2}) {
    const SidedLimitAngles s = sided_limit_angles(ca.region->seen_from(steady_motion(p, v)));
    EXPECT_LT(s.narrow(), last) << v;
    EXPECT_GT(s.wide(), s.narrow()) << v;
    last = s.narrow();
  }
  const double limit = drive_speed_limit(*ca.region, p, DriveSpec{});
  EXPECT_GT(limit, 0.0);
  EXPECT_LT(limit, drive_speed_limit(*analyze_controllability(SegwayModel(SegwayParams{})).region, SegwayParams{}, DriveSpec{}));
}

TEST(SteadyMotion, TheSupervisorsEnvelopeJudgesTheMovingStateNotItsDeviation) {
  // The supervisor judges absolute states: a moving segway leaning 35° on the wide side is
  // recoverable (a margin the rest-centred view would put beyond 1), and one leaning past the
  // narrow side is not, though it is inside the limit angle at rest.
  const SegwayParams p{};
  const SegwayModel m(p);
  const ControllabilityStrip strip = *analyze_controllability(m).strip;
  const SteadyMotion s = steady_motion(p, 1.0);
  const SidedLimitAngles sides = sided_limit_angles(analyze_controllability(m).region->seen_from(s));
  const double wide_sign = sides.positive > sides.negative ? 1.0 : -1.0;
  Vector6 wide = s.state();
  wide[kPhi1] = wide_sign * 35 * kRadPerDeg;
  Vector6 narrow = s.state();
  narrow[kPhi1] = -wide_sign * 20 * kRadPerDeg;
  EXPECT_LT(strip.margin(wide), 1.0);
  EXPECT_GT(strip.margin(Vector6(wide - s.state())), 1.0) << "the deviation alone would read beyond the strip";
  EXPECT_GT(strip.margin(narrow), 1.0);
  EXPECT_LT(strip.margin(Vector6(narrow - s.state())), 1.0) << "the deviation alone would read inside";
  EXPECT_FALSE(recovers_under_full_voltage(m, strip, narrow)) << "20° on the narrow side at 1 m/s cannot be caught";
  Vector6 near_edge = s.state();
  near_edge[kPhi1] = -wide_sign * 0.98 * sides.narrow();
  EXPECT_LT(strip.margin(near_edge), 1.0);
}

TEST(MotionReference, ClipsASpeedBeyondTheLimitAndBoundsAccelerationAndJerk) {
  const SegwayParams p{};
  MotionReference r(p, 1.2, 0.5, 2.0);
  const double dt = 1e-3;
  double a_prev = 0, v_prev = 0, worst_a = 0, worst_j = 0;
  int clipped = 0;
  for (int i = 0; i < 6000; ++i) {
    clipped += r.advance(dt, {DriveMode::kSpeed, 3.0});
    worst_a = std::max(worst_a, std::abs(r.speed() - v_prev) / dt);
    worst_j = std::max(worst_j, std::abs(r.acceleration() - a_prev) / dt);
    v_prev = r.speed();
    a_prev = r.acceleration();
    ASSERT_LE(r.speed(), 1.2);
  }
  EXPECT_EQ(clipped, 6000);
  EXPECT_DOUBLE_EQ(r.speed(), 1.2) << "reached, no overshoot";
  EXPECT_LE(worst_a, 0.5 + 1e-9);
  EXPECT_LE(worst_j, 2 * 2.0 + 1e-6) << "max_jerk, and one step's more where it snaps onto the target";
  EXPECT_DOUBLE_EQ(r.bias_voltage(), 12.0);
  const Vector6 x = r.state();
  EXPECT_DOUBLE_EQ(x[kOmega0], -1.2 / p.R);
  EXPECT_DOUBLE_EQ(x[kPhi0], -r.position() / p.R);
  // Inside the envelope: obeyed, not clipped. A stop: back to 0 at the same bounds.
  EXPECT_FALSE(r.advance(dt, {DriveMode::kSpeed, -1.0}));
  for (int i = 0; i < 6000; ++i) r.advance(dt, {DriveMode::kSpeed, 0.0});
  EXPECT_EQ(r.speed(), 0.0);
  EXPECT_EQ(r.acceleration(), 0.0);
}

TEST(MotionReference, GoesToAPositionAndStopsThere) {
  const SegwayParams p{};
  MotionReference r(p, 1.0, 0.5, 2.0);
  double peak = 0;
  for (int i = 0; i < 20000; ++i) {
    r.advance(1e-3, {DriveMode::kPosition, 3.0});
    peak = std::max(peak, r.speed());
  }
  EXPECT_NEAR(r.position(), 3.0, 0.01);
  EXPECT_NEAR(r.speed(), 0.0, 1e-3);
  EXPECT_NEAR(peak, 1.0, 1e-9) << "cruises at the limit on the way";
  EXPECT_THROW(MotionReference(p, -1.0, 0.5, 2.0), std::invalid_argument);
  EXPECT_THROW(MotionReference(p, 1.0, 0.0, 2.0), std::invalid_argument);
}

TEST(SteadyMotionLaw, AtRestItIsTheSaturatedLawBitForBit) {
  const SegwayModel m{SegwayParams{}};
  const auto saturated = make_control_law(m, {});
  const auto unsaturated = make_control_law(m, {.saturate = false});
  const SteadyMotionLaw at_rest(*unsaturated, steady_motion(m.params(), 0.0), m.params().motor.u0);
  for (int i = 0; i < 200; ++i) {
    Vector6 x;
    for (int k = 0; k < 6; ++k) x[k] = 0.6 * std::sin(1.3 * i + 0.7 * k);
    EXPECT_EQ(at_rest.voltage(x), saturated->voltage(x)) << i;
    EXPECT_EQ(track(*unsaturated, x, Vector6::Zero(), 0.0, 24.0, true), saturated->voltage(x)) << i;
  }
}

TEST(SteadyMotionLaw, TheBasinAt1MsFillsTheNonlinearDomainAtThatSpeed) {
  // The same estimate as at rest (compute_basin and compute_domain on one grid), about the
  // steady motion: deviations, the region seen from it, every finishing law tracking it.
  const SegwayModel m{SegwayParams{}};
  const SteadyMotion s = steady_motion(m.params(), 1.0);
  const auto rest = *analyze_controllability(m).region;
  const ControllabilityRegion region = rest.seen_from(s);
  const auto maxdoa = make_control_law(m, {.saturate = false});
  const auto lqr = make_control_law(m, {.law = "lqr", .saturate = false});
  const SteadyMotionLaw law(*maxdoa, s, m.params().motor.u0), lqr_moving(*lqr, s, m.params().motor.u0);
  const BasinGrid g = BasinGrid::around(rest, 21, 21);
  const BasinMap basin = compute_basin(m, law, region, g);
  const DomainMap domain = compute_domain(m, {&law, &lqr_moving}, region, g);
  const double share = domain_coverage(basin, domain);
  std::printf("1 m/s: basin %d, domain %d, inside the strip at speed %d; basin/domain %.4f, of the strip %.4f\n",
              basin.success, domain.recoverable, basin.inside_strip, share, basin.coverage());
  EXPECT_GE(share, 0.95);
  EXPECT_GT(basin.coverage(), 0.9);
  // Asymmetric: fewer points inside than at rest.
  const BasinMap at_rest = compute_basin(m, *make_control_law(m, ControllerSpec{}), rest, g);
  EXPECT_LT(basin.inside_strip, at_rest.inside_strip);
}
