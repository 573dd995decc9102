#pragma once
/// @file
/// The controllability domain of the bounded-voltage system (Fig. 2) and the limit angle
/// φ1⁰ (Fig. 3).

#include <optional>
#include <string>

#include <Eigen/Dense>

#include "analysis/linearization.h"

namespace segway {

/// With one unstable eigenvalue λ1 and left eigenvector e (eᵀA = λ1 eᵀ), z = e·q obeys
/// z' = λ1 z + β u, β = e·B. |u| ≤ u0 can bring z back to 0 iff |z| < u0|β|/λ1: the strip
/// @f[ P = \{ q : |e \cdot q| < u_0 |\beta| / \lambda_1 \} @f]
struct ControllabilityStrip {
  double lambda1 = 0;       ///< the unstable eigenvalue [1/s]
  Eigen::VectorXd e;        ///< left eigenvector, |e| = 1, sign chosen so that β > 0
  double beta = 0;          ///< e·B [1/(V·s)] per unit of z
  double bound = 0;         ///< u0|β|/λ1, half-width of the strip in z
  double limit_angle = 0;   ///< φ1⁰: where the strip crosses the φ1 axis [rad]
  double limit_rate = 0;    ///< ω1⁰: where it crosses the ω1 axis [rad/s]

  /// |e·q| / bound: < 1 inside the strip, ≥ 1 where no admissible voltage can recover.
  template <class Derived>
  double margin(const Eigen::MatrixBase<Derived>& q) const { return std::abs(e.dot(q)) / bound; }
};

/// The spectrum and, when it has exactly one unstable eigenvalue, the strip.
struct ControllabilityAnalysis {
  Eigen::VectorXcd eigenvalues;               ///< all eigenvalues of A
  int unstable_count = 0;                     ///< eigenvalues with Re λ > tolerance
  std::optional<ControllabilityStrip> strip;  ///< present iff unstable_count == 1 and λ1 real
  std::string reason;                         ///< why strip is absent, empty otherwise
};

/// Counts unstable eigenvalues (Re λ > max(tolerance, 1e-10‖A‖)); builds the strip when there is exactly one.
/// @param phi1_index, omega1_index  where φ1 and ω1 sit in q (1 and n+1 for n DoF).
ControllabilityAnalysis analyze_controllability(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                                const Eigen::Ref<const Eigen::VectorXd>& B, double u0,
                                                Eigen::Index phi1_index, Eigen::Index omega1_index,
                                                double tolerance = 1e-9);

/// The 6-state segway: analyze_controllability(linearize(model)).
ControllabilityAnalysis analyze_controllability(const SegwayModel& model);

/// The rigid pendulum itself (φ2 ≡ φ1, a 2-DoF model): its λ1 and its tilt limit, where
/// both links lean together. Its λ1 and ω1⁰ are the c0 → ∞ limits of the flexible model's.
ControllabilityAnalysis analyze_rigid_pendulum(const SegwayParams& params);

/// The stiffness at which analyze_stiff_limit() evaluates the flexible model.
inline constexpr double kStiffLimitC0 = 1e8;

/// The horizontal asymptote of Fig. 3: φ1⁰ of the flexible model as c0 → ∞ (evaluated at
/// c0 = kStiffLimitC0, where it has converged to better than 1e-5 relative). It is not the
/// rigid pendulum's tilt limit: Fig. 3's state has φ2 = 0, which stretches the spring, and the
/// stiff joint shares that deflection between the links.
ControllabilityAnalysis analyze_stiff_limit(const SegwayParams& params);

}  // namespace segway
