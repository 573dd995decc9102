#include "model/segway_model.h"

#include <cmath>

namespace segway {

SegwayModel::SegwayModel(const SegwayParams& params) : p_(params), a_{} {
  validate(p_);
  a_ = inertia_coefficients(p_);
}

Matrix3 SegwayModel::mass_matrix(const Vector3& phi) const {
  const double c1 = std::cos(phi[1]);
  const double c2 = std::cos(phi[2]);
  const double c12 = std::cos(phi[1] - phi[2]);
  Matrix3 A;
  A << a_.a00, a_.a01 * c1, a_.a02 * c2,
       a_.a01 * c1, a_.a11, a_.a12 * c12,
       a_.a02 * c2, a_.a12 * c12, a_.a22;
  return A;
}

// From d/dt(∂T/∂φ') − ∂T/∂φ with T of eq. (1):
//   row 0: −a01 sinφ1 ω1² − a02 sinφ2 ω2²
//   row 1:  a12 sin(φ1−φ2) ω2²
//   row 2: −a12 sin(φ1−φ2) ω1²
Vector3 SegwayModel::velocity_terms(const Vector3& phi, const Vector3& omega) const {
  const double s1 = std::sin(phi[1]);
  const double s2 = std::sin(phi[2]);
  const double s12 = std::sin(phi[1] - phi[2]);
  const double w1s = omega[1] * omega[1];
  const double w2s = omega[2] * omega[2];
  return Vector3(-a_.a01 * s1 * w1s - a_.a02 * s2 * w2s, a_.a12 * s12 * w2s, -a_.a12 * s12 * w1s);
}

// Π = (a01 g/R) cosφ1 + (a02 g/R) cosφ2 + ½c0(φ1−φ2)²
Vector3 SegwayModel::potential_gradient(const Vector3& phi) const {
  const double k1 = a_.a01 * p_.g / p_.R;
  const double k2 = a_.a02 * p_.g / p_.R;
  const double spring = p_.c0 * (phi[1] - phi[2]);
  return Vector3(0.0, -k1 * std::sin(phi[1]) + spring, -k2 * std::sin(phi[2]) - spring);
}

// Φ = ½ b0 (ω1 − ω2)²
Vector3 SegwayModel::dissipation_gradient(const Vector3& omega) const {
  const double d = p_.b0 * (omega[1] - omega[2]);
  return Vector3(0.0, d, -d);
}

double SegwayModel::motor_torque(double u, const Vector3& omega) const {
  return p_.motor.c_u * u - p_.motor.c_v * (omega[1] - omega[0]);
}

Vector3 SegwayModel::generalized_force(double u, const Vector3& omega) const {
  const double L = motor_torque(u, omega);
  return Vector3(-L, L, 0.0);
}

Vector6 SegwayModel::derivative(const Vector6& x, double u) const { return derivative(x, u, Vector3::Zero()); }

Vector6 SegwayModel::derivative(const Vector6& x, double u, const Vector3& external) const {
  const Vector3 phi = x.head<3>();
  const Vector3 omega = x.tail<3>();
  const Vector3 rhs = generalized_force(u, omega) + external - velocity_terms(phi, omega) -
                      potential_gradient(phi) - dissipation_gradient(omega);
  Vector6 dx;
  dx.head<3>() = omega;
  dx.tail<3>() = mass_matrix(phi).llt().solve(rhs);
  return dx;
}

Vector6 rk4_step(const SegwayModel& model, const Vector6& x, double u, double h, const Vector3& external) noexcept {
  const Vector6 k1 = model.derivative(x, u, external);
  const Vector6 k2 = model.derivative(x + 0.5 * h * k1, u, external);
  const Vector6 k3 = model.derivative(x + 0.5 * h * k2, u, external);
  const Vector6 k4 = model.derivative(x + h * k3, u, external);
  return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

double SegwayModel::kinetic_energy(const Vector6& x) const {
  const Vector3 omega = x.tail<3>();
  return 0.5 * omega.dot(mass_matrix(x.head<3>()) * omega);
}

double SegwayModel::potential_energy(const Vector6& x) const {
  const double d = x[kPhi1] - x[kPhi2];
  return a_.a01 * p_.g / p_.R * std::cos(x[kPhi1]) + a_.a02 * p_.g / p_.R * std::cos(x[kPhi2]) +
         0.5 * p_.c0 * d * d;
}

double SegwayModel::dissipated_power(const Vector6& x) const {
  const double rel = x[kOmega1] - x[kOmega2];
  const double slip = x[kOmega1] - x[kOmega0];
  return p_.b0 * rel * rel + p_.motor.c_v * slip * slip;
}

double SegwayModel::input_power(const Vector6& x, double u) const {
  return p_.motor.c_u * u * (x[kOmega1] - x[kOmega0]);
}

}  // namespace segway
