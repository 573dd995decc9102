#pragma once
/// @file
/// The Frobenius (controllable canonical) form, eqs. (11)-(13).

#include <Eigen/Dense>

#include "analysis/linearization.h"

namespace segway {

/// q = G x (11); x' = D x + e6 u (12) with D the companion matrix of the characteristic
/// polynomial p(s) = s⁶ + a5 s⁵ + … + a0; x1 obeys p(D) x1 = u, and with the unstable root
/// λ1 split off, (D − λ1)(D⁵ + δ5 D⁴ + … + δ1) x1 = u (13).
struct FrobeniusForm {
  Matrix6 G;        ///< q = G x
  Matrix6 G_inv;    ///< x = G⁻¹ q; its first row t1 gives x1 = t1·q
  Matrix6 D;        ///< companion matrix
  Vector6 b;        ///< G⁻¹ B6 = (0, …, 0, 1)
  Eigen::Matrix<double, 7, 1> char_poly;  ///< (a0, a1, …, a5, 1), ascending powers
};

/// Coefficients (ascending, monic, size n+1) of ∏(s − r_i); complex roots must come in pairs.
Eigen::VectorXd poly_from_roots(const Eigen::Ref<const Eigen::VectorXcd>& roots);

/// Characteristic polynomial of a square matrix, ascending and monic.
Eigen::VectorXd characteristic_polynomial(const Eigen::Ref<const Eigen::MatrixXd>& A);

/// Divides a monic polynomial (ascending) by (s − root): returns the quotient (ascending,
/// monic). For eq. (13), the quotient's coefficients are δ1 … δ5, 1.
Eigen::VectorXd deflate(const Eigen::Ref<const Eigen::VectorXd>& poly, double root);

/// Controllability matrix W = [B, AB, …, A⁵B].
Matrix6 controllability_matrix(const LinearModel& lin);

/// @throws std::domain_error when (A6, B6) is not controllable (W numerically singular).
FrobeniusForm frobenius_form(const LinearModel& lin);

}  // namespace segway
