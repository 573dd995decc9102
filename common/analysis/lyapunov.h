#pragma once
/// @file
/// Continuous Lyapunov equation, used to certify convergence in the basin analysis.

#include <Eigen/Dense>

namespace segway {

/// Solves Aᵀ P + P A = −Q for symmetric P (A Hurwitz) by the Kronecker form; small n only.
/// @throws std::domain_error when A is not Hurwitz.
Eigen::MatrixXd solve_lyapunov(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& Q);

}  // namespace segway
