#pragma once
/// @file
/// Nonlinear dynamics of the wheel with a two-link elastic pendulum, eqs. (1)-(7).
/// State x = (φ0, φ1, φ2, ω0, ω1, ω2): wheel rotation and link deflections from the
/// vertical (counter-clockwise, rad) and their rates (rad/s). Wheel centre x_O = −R·φ0.

#include <cmath>

#include <Eigen/Dense>

#include "model/segway_params.h"

namespace segway {

using Vector3 = Eigen::Vector3d;
using Vector6 = Eigen::Matrix<double, 6, 1>;
using Matrix3 = Eigen::Matrix3d;
using Matrix6 = Eigen::Matrix<double, 6, 6>;

/// Index of each state component, for readability at call sites.
enum StateIndex : int { kPhi0 = 0, kPhi1 = 1, kPhi2 = 2, kOmega0 = 3, kOmega1 = 4, kOmega2 = 5 };

/// |u| ≤ u0, eq. (6).
/// Degrees and radians, one meaning each: x_deg * kRadPerDeg is radians, x_rad * kDegPerRad degrees.
inline constexpr double kRadPerDeg = 3.14159265358979323846 / 180.0;
inline constexpr double kDegPerRad = 180.0 / 3.14159265358979323846;

/// A link past horizontal (|φ1| or |φ2| beyond this) is a fall: the one fall angle of the
/// project, for the plant's outcome, the supervisor, the analysis and the board emulator [rad].
inline constexpr double kFallAngle = 1.5707963267948966;  // π/2

/// Whether a link of state x is past horizontal.
inline bool fallen(const Vector6& x) { return std::abs(x[kPhi1]) > kFallAngle || std::abs(x[kPhi2]) > kFallAngle; }

inline double saturate(double u, double u0) { return u > u0 ? u0 : (u < -u0 ? -u0 : u); }

/// The plant. Immutable after construction; every member function is const, reads only
/// its arguments and allocates nothing, so it may run on the control path.
class SegwayModel {
 public:
  /// @throws std::invalid_argument when a parameter is not physical (see validate()).
  explicit SegwayModel(const SegwayParams& params);

  const SegwayParams& params() const { return p_; }
  const InertiaCoefficients& coefficients() const { return a_; }

  /// Kinetic-energy matrix A(φ) of eq. (1), symmetric positive definite.
  Matrix3 mass_matrix(const Vector3& phi) const;
  /// The velocity-squared terms B(φ)·φ'² of eq. (4), derived from (1); B's first column is 0.
  Vector3 velocity_terms(const Vector3& phi, const Vector3& omega) const;
  /// (∂Π/∂φ)ᵀ of eq. (2).
  Vector3 potential_gradient(const Vector3& phi) const;
  /// (∂Φ/∂φ')ᵀ of eq. (3).
  Vector3 dissipation_gradient(const Vector3& omega) const;
  /// Motor torque, eq. (5) with dissipative back-EMF: L = c_u·u − c_v(ω1 − ω0). u is used as
  /// given: saturate it first where the bound (6) applies.
  double motor_torque(double u, const Vector3& omega) const;
  /// Generalised force Q = (−L, L, 0) from δW = L(δφ1 − δφ0).
  Vector3 generalized_force(double u, const Vector3& omega) const;

  /// Eq. (7): ẋ = (ω, A⁻¹(Q − Bφ'² − ∂Π/∂φ − ∂Φ/∂φ')).
  Vector6 derivative(const Vector6& x, double u) const;
  /// The same with an external generalised force added to Q: a disturbance from outside the
  /// machine, e.g. (0, 0, τ) for a torque τ on the upper link about its joint from the world
  /// (δW = τ·δφ2), a push on the rider.
  Vector6 derivative(const Vector6& x, double u, const Vector3& external) const;

  double kinetic_energy(const Vector6& x) const;    ///< T, eq. (1)
  double potential_energy(const Vector6& x) const;  ///< Π, eq. (2), zero reference at y = 0
  double total_energy(const Vector6& x) const { return kinetic_energy(x) + potential_energy(x); }
  /// Power dissipated by the joint and the back-EMF: 2Φ + c_v(ω1 − ω0)² ≥ 0.
  double dissipated_power(const Vector6& x) const;
  /// Power the voltage puts in: c_u·u·(ω1 − ω0). dE/dt = input_power − dissipated_power.
  double input_power(const Vector6& x, double u) const;

 private:
  SegwayParams p_;
  InertiaCoefficients a_;
};

/// One classic RK4 step of (7) over h, the voltage u and an external generalised force held:
/// the one fixed-step integrator of the project (the simulator's rk4, the supervisor's
/// envelope, identification's output error, the rider's Kalman filter). Allocation-free.
Vector6 rk4_step(const SegwayModel& model, const Vector6& x, double u, double h,
                 const Vector3& external = Vector3::Zero()) noexcept;

}  // namespace segway
