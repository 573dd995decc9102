#pragma once
/// @file
/// Infinite-horizon linear-quadratic regulator for q' = A q + B u, the reference design a
/// control engineer tries first.

#include <Eigen/Dense>

#include "analysis/linearization.h"

namespace segway {

/// The regulator and the cost-to-go matrix, as Drake's LinearQuadraticRegulator returns them.
struct LqrResult {
  Eigen::Matrix<double, 1, 6> K;  ///< u = −K q
  Matrix6 S;                      ///< the stabilising solution of the Riccati equation
};

/// Minimises @f[ \int_0^\infty q^T Q q + r u^2 \, dt @f]: S solves the continuous algebraic
/// Riccati equation @f[ A^T S + S A − S B r^{-1} B^T S + Q = 0 @f] and K = r⁻¹BᵀS. S comes
/// from the stable invariant subspace of the Hamiltonian [A, −Br⁻¹Bᵀ; −Q, −Aᵀ].
/// @throws std::invalid_argument when Q is not symmetric positive semi-definite or r ≤ 0;
///         std::domain_error when no stabilising solution exists (Hamiltonian eigenvalues on
///         the imaginary axis: (A, B) not stabilisable or (Q, A) not detectable).
LqrResult linear_quadratic_regulator(const LinearModel& lin, const Matrix6& Q, double r);

}  // namespace segway
