// Nonlinear model (eqs. 1-7): energy balance, structure of B, Jacobian of the linearisation.
#include <gtest/gtest.h>

#include "analysis/linearization.h"
#include "model/paper_scenarios.h"
#include "model/segway_model.h"
#include "refusal.h"
#include "sim/simulator.h"

using namespace segway;

namespace {

SegwayParams conservative() { return {.b0 = 0, .motor = {.c_v = 0}}; }

}  // namespace

TEST(Model, MassMatrixIsSymmetricPositiveDefinite) {
  const SegwayModel m{SegwayParams{}};
  for (double a : {-1.2, -0.3, 0.0, 0.4, 1.1}) {
    const Matrix3 A = m.mass_matrix(Vector3(0.3, a, -0.7 * a));
    EXPECT_TRUE(A.isApprox(A.transpose()));
    EXPECT_GT(A.llt().matrixLLT().diagonal().minCoeff(), 0.0);
  }
}

TEST(Model, VelocityTermsMatchTheLagrangian) {
  // B φ'² = d/dt(∂T/∂φ') − ∂T/∂φ − A φ'': check by finite differences of T along a path.
  const SegwayModel m{SegwayParams{}};
  const Vector3 phi(0.2, 0.4, -0.3), w(1.5, -0.8, 2.1);
  const double h = 1e-6;
  // d/dt(A(φ)ω) with φ' = ω, ω' = 0 minus ∂T/∂φ.
  const Vector3 dAw = (m.mass_matrix(phi + h * w) * w - m.mass_matrix(phi - h * w) * w) / (2 * h);
  Vector3 dT;
  for (int i = 0; i < 3; ++i) {
    Vector3 e = Vector3::Zero();
    e[i] = h;
    dT[i] = (0.5 * w.dot(m.mass_matrix(phi + e) * w) - 0.5 * w.dot(m.mass_matrix(phi - e) * w)) / (2 * h);
  }
  EXPECT_LT((dAw - dT - m.velocity_terms(phi, w)).norm(), 1e-6);
  // The first column of B is zero: ω0 does not appear.
  EXPECT_EQ(m.velocity_terms(phi, Vector3(7.0, 0, 0)).norm(), 0.0);
}

TEST(Model, EnergyIsConservedWithoutDampingOrVoltage) {
  const SegwayModel m{conservative()};
  Simulator sim(m, {.rtol = 1e-12, .atol = 1e-14});
  Vector6 x0 = fig4_initial_state();
  x0[kOmega1] = 0.5;
  sim.reset(0.0, x0);
  const double e0 = m.total_energy(x0);
  double worst = 0;
  for (int k = 0; k < 1000; ++k) {
    ASSERT_EQ(sim.step(0.0, 0.01), StepStatus::kOk);
    worst = std::max(worst, std::abs(m.total_energy(sim.state()) - e0) / std::abs(e0));
  }
  EXPECT_LT(worst, 1e-8) << "relative energy drift over 10 s";
}

TEST(Model, EnergyNeverIncreasesWithDampingAndItsRateIsMinusTheDissipation) {
  const SegwayModel m{SegwayParams{}};
  Simulator sim(m);
  sim.reset(0.0, fig4_initial_state());
  double e_prev = m.total_energy(sim.state());
  for (int k = 0; k < 2000; ++k) {
    ASSERT_EQ(sim.step(0.0, 0.005), StepStatus::kOk);
    const double e = m.total_energy(sim.state());
    EXPECT_LE(e, e_prev + 1e-9 * std::abs(e_prev)) << "at t = " << sim.time();
    e_prev = e;
  }
  // Pointwise: dE/dt along the vector field = −(2Φ + c_v(ω1−ω0)²).
  for (const Vector6& x : {fig4_initial_state(), Vector6((Vector6() << 0.1, 0.3, -0.2, 2, -1, 3).finished())}) {
    const Vector6 dx = m.derivative(x, 0.0);
    const double h = 1e-6;
    const double dE = (m.total_energy(x + h * dx) - m.total_energy(x - h * dx)) / (2 * h);
    EXPECT_NEAR(dE, -m.dissipated_power(x), 1e-5 * (1 + m.dissipated_power(x)));
    EXPECT_GE(m.dissipated_power(x), 0.0);
  }
}

TEST(Model, WithVoltageEnergyChangesByTheMotorsWork) {
  const SegwayModel m{SegwayParams{}};
  Simulator sim(m, {.rtol = 1e-11, .atol = 1e-13});
  sim.reset(0.0, fig4_initial_state());
  const double u = 10.0, dt = 1e-4;
  double work = 0, lost = 0;
  const double e0 = m.total_energy(sim.state());
  for (int k = 0; k < 5000; ++k) {  // trapezoidal quadrature of the powers
    const Vector6 a = sim.state();
    ASSERT_EQ(sim.step(u, dt), StepStatus::kOk);
    const Vector6 b = sim.state();
    work += 0.5 * dt * (m.input_power(a, u) + m.input_power(b, u));
    lost += 0.5 * dt * (m.dissipated_power(a) + m.dissipated_power(b));
  }
  const double de = m.total_energy(sim.state()) - e0;
  EXPECT_NEAR(de, work - lost, 1e-5 * (std::abs(work) + std::abs(lost)));
  EXPECT_GT(std::abs(work), 1.0);  // the voltage did real work
}

TEST(Model, AnExternalTorqueOnALinkDoesTheWorkOfATorqueOnThatLink) {
  // A push (the plant scenario's): a torque tau on link 2 (then link 1) from the world is the
  // generalised force tau on its angle, so the energy changes by the motor's work plus the
  // integral of tau * omega_link, less what is dissipated.
  const SegwayModel m{SegwayParams{}};
  for (const int link : {1, 2}) {
    Simulator sim(m, {.rtol = 1e-11, .atol = 1e-13});
    sim.reset(0.0, fig4_initial_state());
    const Vector3 q = 40.0 * Vector3::Unit(link);
    sim.set_disturbance(q);
    const double u = 5.0, dt = 1e-4;
    double work = 0, pushed = 0, lost = 0;
    const double e0 = m.total_energy(sim.state());
    for (int k = 0; k < 3000; ++k) {
      const Vector6 a = sim.state();
      ASSERT_EQ(sim.step(u, dt), StepStatus::kOk);
      const Vector6 b = sim.state();
      work += 0.5 * dt * (m.input_power(a, u) + m.input_power(b, u));
      pushed += 0.5 * dt * q[link] * (a[3 + link] + b[3 + link]);
      lost += 0.5 * dt * (m.dissipated_power(a) + m.dissipated_power(b));
    }
    const double de = m.total_energy(sim.state()) - e0;
    EXPECT_NEAR(de, work + pushed - lost, 1e-5 * (std::abs(work) + std::abs(pushed) + std::abs(lost))) << "link " << link;
    EXPECT_GT(std::abs(pushed), 0.5) << "link " << link << ": the push did real work";
    // And the right-hand side: the push enters as A^-1 (0, .., tau, ..).
    const Vector6 x = fig4_initial_state();
    const Vector6 d = m.derivative(x, u, q) - m.derivative(x, u);
    const Vector3 expect = m.mass_matrix(x.head<3>()).llt().solve(q);
    EXPECT_LT((d.tail<3>() - expect).norm(), 1e-12);
    EXPECT_EQ(d.head<3>().norm(), 0.0);
  }
}

TEST(Model, LinearizationEqualsCentralDifferenceJacobian) {
  for (double c0 : {100.0, 300.0, 500.0}) {
    const SegwayModel m({.c0 = c0});
    const LinearModel lin = linearize(m);
    Matrix6 J;
    const double h = 1e-6;
    for (int i = 0; i < 6; ++i) {
      Vector6 e = Vector6::Zero();
      e[i] = h;
      J.col(i) = (m.derivative(e, 0.0) - m.derivative(-e, 0.0)) / (2 * h);
    }
    const Vector6 Bj = (m.derivative(Vector6::Zero(), h) - m.derivative(Vector6::Zero(), -h)) / (2 * h);
    EXPECT_LT((J - lin.A).norm(), 1e-6 * lin.A.norm()) << "c0 = " << c0;
    EXPECT_LT((Bj - lin.B).norm(), 1e-6 * lin.B.norm()) << "c0 = " << c0;
  }
}

TEST(Model, RefusesNonPhysicalParameters) {
  EXPECT_THROW(SegwayModel({.m1 = -1}), std::invalid_argument);
  EXPECT_THROW(SegwayModel({.c0 = std::nan("")}), std::invalid_argument);
  EXPECT_NE(test::refusal([] { SegwayModel({.motor = {.u0 = 0}}); }).find("u0"), std::string::npos);
}

TEST(Model, NameplateGivesCuAndCv) {
  const MotorParams m = motor_from_nameplate({.stall_torque = 48, .rated_torque = 24, .nominal_speed = 6, .nominal_voltage = 24});
  EXPECT_DOUBLE_EQ(m.c_u, 2.0);
  EXPECT_DOUBLE_EQ(m.c_v, 4.0);
  EXPECT_DOUBLE_EQ(m.u0, 24.0);
  EXPECT_THROW(motor_from_nameplate({.stall_torque = 10, .rated_torque = 20, .nominal_speed = 6, .nominal_voltage = 24}),
               std::invalid_argument);
}
