#include "control/lqr.h"

#include <cmath>
#include <stdexcept>

namespace segway {

LqrResult linear_quadratic_regulator(const LinearModel& lin, const Matrix6& Q, double r) {
  if (!(std::isfinite(r) && r > 0)) throw std::invalid_argument("LQR: r must be a finite number > 0");
  if (!Q.allFinite() || (Q - Q.transpose()).norm() > 1e-12 * (1.0 + Q.norm()))
    throw std::invalid_argument("LQR: Q must be finite and symmetric");
  if (Eigen::SelfAdjointEigenSolver<Matrix6>(Q).eigenvalues().minCoeff() < -1e-12 * (1.0 + Q.norm()))
    throw std::invalid_argument("LQR: Q must be positive semi-definite");
  using Matrix12 = Eigen::Matrix<double, 12, 12>;
  Matrix12 H;
  H << lin.A, -(lin.B * lin.B.transpose()) / r, -Q, -lin.A.transpose();
  const Eigen::ComplexEigenSolver<Matrix12> es(H, true);
  if (es.info() != Eigen::Success) throw std::domain_error("LQR: Hamiltonian eigen-decomposition failed");
  Eigen::Matrix<std::complex<double>, 12, 6> X;
  int n = 0;
  const double axis = 1e-9 * (1.0 + H.norm());
  for (int i = 0; i < 12; ++i) {
    const double re = es.eigenvalues()[i].real();
    if (std::abs(re) <= axis) throw std::domain_error("LQR: Hamiltonian eigenvalue on the imaginary axis");
    if (re < 0 && n < 6) X.col(n++) = es.eigenvectors().col(i);
  }
  if (n != 6) throw std::domain_error("LQR: no 6-dimensional stable subspace");
  const Eigen::Matrix<std::complex<double>, 6, 6> X1 = X.topRows<6>(), X2 = X.bottomRows<6>();
  // S = X2 X1⁻¹, i.e. solve X1ᵀ Sᵀ = X2ᵀ (one factorisation, also the singularity check).
  const Eigen::PartialPivLU<Eigen::Matrix<std::complex<double>, 6, 6>> lu(X1.transpose());
  if (std::abs(lu.determinant()) < 1e-300) throw std::domain_error("LQR: singular stable subspace basis");
  const Eigen::Matrix<std::complex<double>, 6, 6> Sc = lu.solve(X2.transpose()).transpose();
  LqrResult out;
  out.S = Sc.real();
  out.S = 0.5 * (out.S + out.S.transpose()).eval();
  out.K = (lin.B.transpose() * out.S) / r;
  if (!out.K.allFinite()) throw std::domain_error("LQR: non-finite gain");
  return out;
}

}  // namespace segway
