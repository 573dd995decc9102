#pragma once
/// @file
/// The linear model about the upright equilibrium, eqs. (8)-(10).

#include <Eigen/Dense>

#include "model/segway_model.h"

namespace segway {

/// Eq. (8): A3 φ'' + B3 φ' + C3 φ = b3 u.
struct SecondOrderLinearModel {
  Matrix3 A3;  ///< kinetic-energy matrix at φ = 0
  Matrix3 B3;  ///< damping: inter-link b0 plus the motor's back-EMF c_v
  Matrix3 C3;  ///< stiffness: spring c0 minus gravity
  Vector3 b3;  ///< input: c_u·(−1, 1, 0)
};

/// Eqs. (9)-(10): q' = A6 q + B6 u with q = (φ, ω).
struct LinearModel {
  Matrix6 A;
  Vector6 B;
};

/// Eq. (8) from the analytic derivatives of (1)-(5) at φ = ω = 0.
SecondOrderLinearModel linearize_second_order(const SegwayModel& model);

/// Eq. (9): A6 = [0 E; −A3⁻¹C3 −A3⁻¹B3], B6 = [0; A3⁻¹b3].
LinearModel linearize(const SegwayModel& model);

/// The same first-order form for any (A, B, C, b) of eq. (8) of n degrees of freedom.
void to_first_order(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                    const Eigen::Ref<const Eigen::MatrixXd>& C, const Eigen::Ref<const Eigen::VectorXd>& b,
                    Eigen::MatrixXd& A_out, Eigen::VectorXd& B_out);

/// The rigid pendulum (c0 → ∞, φ2 ≡ φ1): the 2-DoF linear model (φ0, φ1) in first-order
/// form, the asymptote of Fig. 3. b0 drops out since the links never move relatively.
void linearize_rigid(const SegwayParams& params, Eigen::MatrixXd& A_out, Eigen::VectorXd& B_out);

}  // namespace segway
