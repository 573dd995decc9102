// The linear null-controllable region for two unstable modes (analysis/null_controllable.h),
// checked against brute force: the largest η·z0 over every piecewise-constant input (RK4 pulse
// responses, no closed form), reverse-time reachable sets, and forward simulation from just
// inside and just outside the boundary.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "analysis/controllability.h"
#include "analysis/null_controllable.h"
#include "refusal.h"
#include "states.h"

using namespace segway;

namespace {
struct Case {
  const char* name;
  Eigen::Matrix2d Lambda;
  Eigen::Vector2d b;
  double u0;
};

Eigen::Matrix2d mat(double a, double b, double c, double d) { return (Eigen::Matrix2d() << a, b, c, d).finished(); }

std::vector<Case> cases() {
  std::vector<Case> out = {
      {"real, diagonal", mat(0.5, 0.0, 0.0, 3.0), Eigen::Vector2d(1.0, -2.0), 24.0},
      {"real, coupled", mat(1.2, 0.7, -0.4, 2.5), Eigen::Vector2d(0.3, 1.0), 5.0},  // real eigenvalues, not diagonal
      {"complex pair", mat(1.0, -2.0, 2.0, 1.0), Eigen::Vector2d(1.0, 0.3), 24.0},  // 1 ± 2i
      {"complex, many switches", mat(0.3, -4.0, 1.0, 0.6), Eigen::Vector2d(-0.2, 0.5), 2.0}};  // slow, lightly damped
  // The segway with a 60 kg rider, its two unstable modes as analyze_controllability has them.
  const auto a = analyze_controllability(SegwayModel({.m2 = 60}));
  if (a.region && a.region->plane) out.push_back({"segway m2 = 60", a.region->plane->Lambda(), a.region->plane->b(), 24.0});
  return out;
}

/// RK4 of y' = M y + c·u with u constant over [0, h].
Eigen::Vector2d rk4(const Eigen::Matrix2d& M, const Eigen::Vector2d& c, const Eigen::Vector2d& y, double u, double h) {
  auto f = [&](const Eigen::Vector2d& x) { return Eigen::Vector2d(M * x + c * u); };
  const Eigen::Vector2d k1 = f(y), k2 = f(y + 0.5 * h * k1), k3 = f(y + 0.5 * h * k2), k4 = f(y + h * k3);
  return y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
}

double slowest_rate(const Eigen::Matrix2d& L) {
  const Eigen::Vector2cd ev = L.eigenvalues();
  return std::min(ev[0].real(), ev[1].real());
}
}  // namespace

TEST(NullControllableRegion, SupportIsTheLargestReachOfAnyPiecewiseConstantInput) {
  // z0 is null-controllable iff z0 = −∫ e^{−Λt} b u dt for some |u| ≤ u0. With u constant on
  // [t_k, t_k + h), z0 = −Σ G_k u_k, G_k the pulse responses; the largest η·z0 over all such
  // inputs is u0 Σ |η·G_k| (each u_k = −u0·sign(η·G_k)). G_k from RK4 of the adjoint ODE.
  for (const Case& c : cases()) {
    const NullControllableRegion2 region(c.Lambda, c.b, c.u0);
    const double h = 2e-3, horizon = 30.0 / slowest_rate(c.Lambda);
    std::vector<Eigen::Vector2d> G;
    // w(t) = e^{−Λt}b: w' = −Λw; G_k = ∫ w over the step (Simpson on RK4 midpoints).
    Eigen::Vector2d w = c.b;
    for (double t = 0; t < horizon; t += h) {
      const Eigen::Vector2d mid = rk4(-c.Lambda, Eigen::Vector2d::Zero(), w, 0.0, 0.5 * h);
      const Eigen::Vector2d end = rk4(-c.Lambda, Eigen::Vector2d::Zero(), mid, 0.0, 0.5 * h);
      G.push_back(h / 6.0 * (w + 4 * mid + end));
      w = end;
    }
    double worst = 0;
    for (int k = 0; k < 360; ++k) {
      const double th = 2 * M_PI * k / 360;
      const Eigen::Vector2d eta(std::cos(th), std::sin(th));
      double brute = 0;
      for (const auto& g : G) brute += std::abs(eta.dot(g));
      brute *= c.u0;
      const double polygon = region.support(eta);
      const double extremal = eta.dot(region.extremal_point(eta));
      worst = std::max({worst, std::abs(polygon - brute) / brute, std::abs(extremal - brute) / brute});
      // And the gauge of the brute-force extremal point is 1.
      Eigen::Vector2d z = Eigen::Vector2d::Zero();
      for (const auto& g : G) z += c.u0 * (eta.dot(g) >= 0 ? 1.0 : -1.0) * g;
      EXPECT_NEAR(region.gauge(z), 1.0, 1e-4) << c.name << ", direction " << th;
    }
    EXPECT_LT(worst, 1e-4) << c.name;
    EXPECT_GT(region.area(), 0.0) << c.name;
    std::printf("%-24s %s, %zu boundary vertices, area %.5g, support vs brute force within %.2g\n", c.name,
                region.complex_pair() ? "complex" : "real", region.boundary().size(), region.area(), worst);
  }
}

TEST(NullControllableRegion, NoReverseTimeTrajectoryFromZeroLeavesIt) {
  // Everything reachable from 0 in reverse time (y' = −Λy − b u) under |u| ≤ u0 is
  // null-controllable: random bang-bang and random-level inputs must all end inside.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (const Case& c : cases()) {
    const NullControllableRegion2 region(c.Lambda, c.b, c.u0);
    const double horizon = 25.0 / slowest_rate(c.Lambda), h = 5e-3;
    double largest = 0;
    for (int run = 0; run < 300; ++run) {
      Eigen::Vector2d y = Eigen::Vector2d::Zero();
      const bool bang = run % 2 == 0;
      double u = c.u0 * (unit(rng) < 0.5 ? 1 : -1), next_switch = unit(rng) * 4.0 / slowest_rate(c.Lambda);
      for (double t = 0; t < horizon; t += h) {
        if (t >= next_switch) {
          u = bang ? -u : c.u0 * (2 * unit(rng) - 1);
          next_switch = t + unit(rng) * 2.0 / slowest_rate(c.Lambda);
        }
        y = rk4(-c.Lambda, -c.b, y, u, h);
      }
      largest = std::max(largest, region.gauge(y));
    }
    EXPECT_LE(largest, 1.0 + 1e-6) << c.name;
    EXPECT_GT(largest, 0.5) << c.name << ": the sample reached near the edge, so the check is not vacuous";
  }
}

TEST(NullControllableRegion, JustInsideIsBroughtBackJustOutsideIsNot) {
  // Inside: for 32 directions η, the bang-bang input u_k = −u0·sign(η·G_k) over a finite
  // horizon T (G_k the pulse responses of the sampled system, RK4 steps in long double) brings
  // z0 = −Σ G_k u_k exactly to 0 at T; simulated forward from z0 it ends at 0 (to rounding),
  // and z0 lies just inside the region (gauge in [0.9, 1]). Outside: from 1.03 of the boundary
  // neither the steepest-descent input u = −u0·sign(∇gauge·b) nor any of 40 random bang-bang
  // inputs (16 directions) ever comes closer than the boundary: all diverge.
  using Vec = Eigen::Matrix<long double, 2, 1>;
  using Mat = Eigen::Matrix<long double, 2, 2>;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (const Case& c : cases()) {
    const NullControllableRegion2 region(c.Lambda, c.b, c.u0);
    const double h = 1e-3;
    // One RK4 step of z' = Λz + b u is z ↦ M z + N u.
    const Mat L = c.Lambda.cast<long double>();
    const Vec bb = c.b.cast<long double>();
    auto step = [&](const Vec& z, long double u) {
      auto f = [&](const Vec& x) { return Vec(L * x + bb * u); };
      const Vec k1 = f(z), k2 = f(z + 0.5L * h * k1), k3 = f(z + 0.5L * h * k2), k4 = f(z + h * k3);
      return Vec(z + h / 6.0L * (k1 + 2 * k2 + 2 * k3 + k4));
    };
    Mat M;
    M << step(Vec(1, 0), 0), step(Vec(0, 1), 0);  // column by column
    const Vec N = step(Vec(0, 0), 1);
    const Mat Minv = M.inverse();
    const int steps = int(std::ceil(3.5 / slowest_rate(c.Lambda) / h));
    std::vector<Vec> G(static_cast<std::size_t>(steps));  // z_K = M^K (z0 + Σ M^{−(k+1)} N u_k)
    Mat P = Minv;
    for (auto& g : G) {
      g = P * N;
      P = Minv * P;
    }
    int inside_ok = 0;
    double lowest = 1, highest = 0, residual = 0;
    for (int k = 0; k < 32; ++k) {
      const double th = 2 * M_PI * (k + 0.5) / 32;
      const Vec eta(std::cos(th), std::sin(th));
      std::vector<long double> u(G.size());
      Vec z0 = Vec::Zero();
      for (std::size_t j = 0; j < G.size(); ++j) {
        u[j] = eta.dot(G[j]) >= 0 ? -c.u0 : c.u0;
        z0 -= G[j] * u[j];
      }
      Vec z = z0;
      for (std::size_t j = 0; j < G.size(); ++j) z = step(z, u[j]);
      const double gauge = region.gauge(z0.cast<double>());
      lowest = std::min(lowest, gauge);
      highest = std::max(highest, gauge);
      residual = std::max(residual, double(z.norm() / z0.norm()));
      // The forward run amplifies rounding by e^{λmax T} (10^13.7 for the segway's modes).
      inside_ok += double(z.norm() / z0.norm()) < 1e-3 && gauge <= 1.0 && gauge >= 0.9;
    }
    EXPECT_EQ(inside_ok, 32) << c.name << ": gauges of the certified points " << lowest << " ... " << highest
                           << ", largest |z(T)|/|z0| " << residual;

    const double horizon = 40.0 / slowest_rate(c.Lambda);
    int outside_escaped = 0, outside_runs = 0;
    for (int k = 0; k < 16; ++k) {
      const double th = 2 * M_PI * (k + 0.5) / 16;
      const Eigen::Vector2d ray(std::cos(th), std::sin(th));
      const Eigen::Vector2d edge = ray / region.gauge(ray);
      for (int run = 0; run < 41; ++run) {
        Eigen::Vector2d z = 1.03 * edge;
        double u = c.u0 * (unit(rng) < 0.5 ? 1 : -1), next_switch = unit(rng) * 3.0 / slowest_rate(c.Lambda);
        double closest = region.gauge(z);
        for (double t = 0; t < horizon && region.gauge(z) < 50; t += h) {
          if (run == 0) u = region.steepest_input(z);
          else if (t >= next_switch) {
            u = -u;
            next_switch = t + unit(rng) * 3.0 / slowest_rate(c.Lambda);
          }
          z = rk4(c.Lambda, c.b, z, u, h);
          closest = std::min(closest, region.gauge(z));
        }
        ++outside_runs;
        outside_escaped += region.gauge(z) >= 50 && closest > 0.999;
      }
    }
    EXPECT_EQ(outside_escaped, outside_runs) << c.name;
  }
}

TEST(NullControllableRegion, RefusesAStableOrUncontrollableSystemSayingWhich) {
  EXPECT_THROW(NullControllableRegion2(mat(1, 0, 0, -2), Eigen::Vector2d(1, 1), 24.0), std::invalid_argument);
  const Eigen::Matrix2d L = mat(1, 0, 0, 2);
  const std::string what = test::refusal([&] { NullControllableRegion2(L, Eigen::Vector2d(1, 0), 24.0); });
  EXPECT_NE(what.find("not controllable"), std::string::npos) << what;
  EXPECT_THROW(NullControllableRegion2(L, Eigen::Vector2d(1, 1), 0.0), std::invalid_argument);
}

TEST(ControllabilityRegion, RefusesThreeUnstableModesOrAnUncontrollableOneNamingIt) {
  Eigen::MatrixXd A = Eigen::Vector4d(1.0, 2.0, 3.0, -1.0).asDiagonal();
  Eigen::VectorXd B = Eigen::Vector4d(1, 1, 1, 1);
  auto a = analyze_controllability(A, B, 24.0, 1, 3);
  EXPECT_EQ(a.unstable_count, 3);
  EXPECT_FALSE(a.region);
  EXPECT_NE(a.region_reason.find("3 unstable eigenvalues"), std::string::npos) << a.region_reason;
  A = Eigen::Vector4d(1.0, 2.0, -1.0, -2.0).asDiagonal();
  B = Eigen::Vector4d(1, 0, 1, 1);
  a = analyze_controllability(A, B, 24.0, 1, 3);
  EXPECT_FALSE(a.region);
  EXPECT_NE(a.region_reason.find("eigenvalue 2 1/s is not controllable"), std::string::npos) << a.region_reason;
  B = Eigen::Vector4d(1, 1, 0, 1);  // a stable mode without input does not limit the region
  a = analyze_controllability(A, B, 24.0, 1, 3);
  ASSERT_TRUE(a.region) << a.region_reason;
  EXPECT_EQ(a.region->modes, 2);
}

TEST(ControllabilityRegion, IsTheStripAtThePapersValues) {
  const SegwayModel m{SegwayParams{}};
  const auto a = analyze_controllability(m);
  ASSERT_TRUE(a.strip);
  ASSERT_TRUE(a.region);
  EXPECT_EQ(a.region->modes, 1);
  EXPECT_EQ(a.region->limit_angle, a.strip->limit_angle);
  EXPECT_EQ(a.region->limit_rate, a.strip->limit_rate);
  EXPECT_NEAR(a.region->limit_angle * 180 / M_PI, 28.13, 0.005);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n;
  for (int i = 0; i < 1000; ++i) {
    Vector6 q;
    for (int k = 0; k < 6; ++k) q[k] = 0.3 * n(rng);
    EXPECT_EQ(a.region->margin(q), a.strip->margin(q));
  }
}

TEST(ControllabilityRegion, TwoModesAboveTheRiderThresholdWithTheIssuesFigures) {
  // The issue: a second unstable eigenvalue 0.58 1/s at m2 = 60, 1.8 at 70, 3.2 at 100; the
  // region reaches φ1 ≈ 25° at m2 = 60 and ≈ 10° at m2 = 100 (other states zero), u0 = 24 V.
  struct Expect {
    double m2, lambda2, limit_deg;
  };
  for (const Expect x : {Expect{60, 0.58, 25}, Expect{70, 1.8, NAN}, Expect{100, 3.2, 10}}) {
    const SegwayModel m({.m2 = x.m2});
    const auto a = analyze_controllability(m);
    EXPECT_EQ(a.unstable_count, 2) << x.m2;
    ASSERT_TRUE(a.region) << a.region_reason;
    ASSERT_EQ(a.region->modes, 2);
    EXPECT_FALSE(a.strip);
    EXPECT_NEAR(a.region->unstable_eigenvalues[0].real(), x.lambda2, 0.05) << x.m2;
    EXPECT_EQ(a.region->unstable_eigenvalues[0].imag(), 0.0);
    if (!std::isnan(x.limit_deg)) EXPECT_NEAR(a.region->limit_angle * 180 / M_PI, x.limit_deg, 1.5) << x.m2;
    // E spans the unstable left subspace: E A = Λ E.
    const LinearModel lin = linearize(m);
    Eigen::MatrixXd E(2, 6);
    E.row(0) = a.region->e1.transpose();
    E.row(1) = a.region->e2.transpose();
    EXPECT_LT((E * lin.A - a.region->plane->Lambda() * E).norm(), 1e-8 * lin.A.norm());
    EXPECT_LT((E * E.transpose() - Eigen::Matrix2d::Identity()).norm(), 1e-12);
    EXPECT_NEAR(a.region->margin(test::lean(a.region->limit_angle)), 1.0, 1e-12);
    EXPECT_GT(a.region->area_phi1_omega1, 0.0);
    EXPECT_TRUE(std::isfinite(a.region->area_phi1_omega1));
    std::printf("m2 = %g: unstable %.4f and %.4f 1/s, limit angle %.2f deg, limit rate %.3f rad/s, area %.3f rad^2/s\n",
                x.m2, a.region->unstable_eigenvalues[0].real(), a.region->unstable_eigenvalues[1].real(),
                a.region->limit_angle * 180 / M_PI, a.region->limit_rate, a.region->area_phi1_omega1);
  }
}

TEST(ControllabilityRegion, JoinsTheStripContinuouslyAtTheThreshold) {
  // As the second eigenvalue crosses 0 the region's slow extent u0|b2|/λ2 goes to infinity and
  // the region becomes the strip of the fast mode: the limit angle is continuous there.
  double lo = 55, hi = 60;  // one unstable mode at lo, two at hi
  for (int i = 0; i < 50; ++i) {
    const double m2 = 0.5 * (lo + hi);
    (analyze_controllability(SegwayModel({.m2 = m2})).unstable_count == 1 ? lo : hi) = m2;
  }
  const auto a = analyze_controllability(SegwayModel({.m2 = lo - 1e-3})),
             b = analyze_controllability(SegwayModel({.m2 = hi + 1e-3}));
  ASSERT_TRUE(a.region && b.region) << b.region_reason;
  EXPECT_EQ(a.region->modes, 1);
  EXPECT_EQ(b.region->modes, 2);
  EXPECT_NEAR(b.region->limit_angle, a.region->limit_angle, 0.01 * a.region->limit_angle);
  std::printf("threshold m2 = %.4f kg: limit angle %.3f deg below, %.3f deg above\n", hi,
              a.region->limit_angle * 180 / M_PI, b.region->limit_angle * 180 / M_PI);
}
