// Linear analysis (eqs. 8-13), the controllability strip and Fig. 3's claims.
#include <gtest/gtest.h>

#include "analysis/controllability.h"
#include "analysis/frobenius.h"
#include "analysis/linearization.h"
#include "states.h"

using namespace segway;

namespace {
double limit_angle(double c0, double b0) {
  const auto a = analyze_controllability(SegwayModel({.c0 = c0, .b0 = b0}));
  EXPECT_TRUE(a.strip.has_value()) << "c0 = " << c0 << ", b0 = " << b0 << ": " << a.reason;
  return a.strip ? a.strip->limit_angle : NAN;
}
}  // namespace

TEST(Controllability, ExactlyOneUnstableEigenvalueOverThePapersRange) {
  for (double b0 : {5.0, 15.0, 25.0})
    for (double c0 = 100; c0 <= 500; c0 += 10) {
      const auto a = analyze_controllability(SegwayModel({.c0 = c0, .b0 = b0}));
      EXPECT_EQ(a.unstable_count, 1) << "c0 = " << c0 << ", b0 = " << b0;
      ASSERT_TRUE(a.strip);
      EXPECT_GT(a.strip->lambda1, 0);
    }
}

TEST(Controllability, RefusesWhenTwoModesAreUnstable) {
  const auto a = analyze_controllability(SegwayModel({.c0 = 30}));  // a soft joint: both links fall on their own
  EXPECT_EQ(a.unstable_count, 2);
  EXPECT_FALSE(a.strip.has_value());
  EXPECT_NE(a.reason.find("2 unstable"), std::string::npos);
}

TEST(Controllability, StripIsTheSetAVoltageCanRecover) {
  const SegwayModel m{SegwayParams{}};
  const LinearModel lin = linearize(m);
  const auto a = analyze_controllability(m);
  ASSERT_TRUE(a.strip);
  const auto& s = *a.strip;
  // e is a left eigenvector: eᵀA = λ1 eᵀ.
  EXPECT_LT((s.e.transpose() * lin.A - s.lambda1 * s.e.transpose()).norm(), 1e-9);
  EXPECT_NEAR(s.bound, m.params().motor.u0 * s.beta / s.lambda1, 1e-12);
  // On the φ1 axis the margin is 1 exactly at φ1⁰.
  EXPECT_NEAR(s.margin(test::lean(s.limit_angle)), 1.0, 1e-12);
  EXPECT_NEAR(s.margin(test::lean(0, s.limit_rate)), 1.0, 1e-12);
}

TEST(Fig3, LimitAngleGrowsWithStiffness) {
  for (double b0 : {5.0, 15.0, 25.0}) {
    double prev = 0;
    for (double c0 = 100; c0 <= 500; c0 += 20) {
      const double a = limit_angle(c0, b0);
      EXPECT_GT(a, prev) << "c0 = " << c0 << ", b0 = " << b0;
      prev = a;
    }
  }
}

TEST(Fig3, LimitAngleFallsWithDamping) {
  for (double c0 = 100; c0 <= 500; c0 += 50) {
    EXPECT_GT(limit_angle(c0, 5), limit_angle(c0, 15)) << "c0 = " << c0;
    EXPECT_GT(limit_angle(c0, 15), limit_angle(c0, 25)) << "c0 = " << c0;
  }
}

TEST(Fig3, LimitAngleApproachesTheStiffLimit) {
  for (double b0 : {5.0, 15.0, 25.0}) {
    SegwayParams p{.b0 = b0};
    const auto stiff = analyze_stiff_limit(p);
    ASSERT_TRUE(stiff.strip);
    const double asymptote = stiff.strip->limit_angle;
    double prev_gap = INFINITY;
    for (double c0 : {100.0, 500.0, 5e3, 5e4, 5e5}) {
      const double gap = asymptote - limit_angle(c0, b0);
      EXPECT_GT(gap, 0) << "below the asymptote at c0 = " << c0;
      EXPECT_LT(gap, prev_gap) << "gap shrinks at c0 = " << c0;
      prev_gap = gap;
    }
    EXPECT_LT(prev_gap / asymptote, 1e-3);
    // Converged: ten times softer changes it by < 1e-5.
    p.c0 = kStiffLimitC0 / 10;
    EXPECT_NEAR(analyze_controllability(SegwayModel(p)).strip->limit_angle, asymptote, 1e-5 * asymptote);
    // And its eigenvalue is the rigid pendulum's, computed from the independent 2-DoF model.
    const auto rigid = analyze_rigid_pendulum(p);
    ASSERT_TRUE(rigid.strip);
    EXPECT_NEAR(stiff.strip->lambda1, rigid.strip->lambda1, 1e-5 * rigid.strip->lambda1);
  }
}

TEST(Frobenius, TransformsToCompanionFormAndSplitsOffLambda1) {
  const SegwayModel m{SegwayParams{}};
  const LinearModel lin = linearize(m);
  const FrobeniusForm f = frobenius_form(lin);
  EXPECT_LT((f.G_inv * lin.A * f.G - f.D).norm(), 1e-6 * f.D.norm());
  EXPECT_LT((f.G_inv * lin.B - f.b).norm(), 1e-9);
  const auto a = analyze_controllability(m);
  ASSERT_TRUE(a.strip);
  // (s − λ1)·(s⁵ + δ5 s⁴ + … + δ1) = p(s).
  const Eigen::VectorXd delta = deflate(f.char_poly, a.strip->lambda1);
  ASSERT_EQ(delta.size(), 6);
  Eigen::VectorXd back = Eigen::VectorXd::Zero(7);
  for (int k = 0; k < 6; ++k) {
    back[k + 1] += delta[k];
    back[k] -= a.strip->lambda1 * delta[k];
  }
  EXPECT_LT((back - f.char_poly).norm(), 1e-9 * f.char_poly.norm());
  // The quintic keeps the stable roots and the cyclic zero; nothing unstable is left.
  Eigen::MatrixXd comp = Eigen::MatrixXd::Zero(5, 5);
  comp.topRightCorner(4, 4).setIdentity();
  comp.row(4) = -delta.head(5).transpose();
  EXPECT_LT(Eigen::EigenSolver<Eigen::MatrixXd>(comp).eigenvalues().real().maxCoeff(), 1e-6);
}
