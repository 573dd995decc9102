#include "analysis/frobenius.h"

#include <stdexcept>

namespace segway {

Eigen::VectorXd poly_from_roots(const Eigen::Ref<const Eigen::VectorXcd>& roots) {
  const Eigen::Index n = roots.size();
  Eigen::VectorXcd c = Eigen::VectorXcd::Zero(n + 1);
  c[0] = 1.0;  // running product, ascending powers
  for (Eigen::Index k = 0; k < n; ++k) {
    for (Eigen::Index j = k + 1; j > 0; --j) c[j] = c[j - 1] - roots[k] * c[j];
    c[0] = -roots[k] * c[0];
  }
  return c.real();
}

Eigen::VectorXd characteristic_polynomial(const Eigen::Ref<const Eigen::MatrixXd>& A) {
  Eigen::EigenSolver<Eigen::MatrixXd> es(A, false);
  return poly_from_roots(es.eigenvalues());
}

Eigen::VectorXd deflate(const Eigen::Ref<const Eigen::VectorXd>& poly, double root) {
  const Eigen::Index n = poly.size() - 1;  // degree
  Eigen::VectorXd q(n);
  double carry = poly[n];
  for (Eigen::Index k = n - 1; k >= 0; --k) {  // synthetic division from the top
    q[k] = carry;
    carry = poly[k] + root * carry;
  }
  return q;
}

Matrix6 controllability_matrix(const LinearModel& lin) {
  Matrix6 W;
  Vector6 col = lin.B;
  for (int k = 0; k < 6; ++k) {
    W.col(k) = col;
    col = lin.A * col;
  }
  return W;
}

FrobeniusForm frobenius_form(const LinearModel& lin) {
  const Matrix6 W = controllability_matrix(lin);
  const Eigen::FullPivLU<Matrix6> lu(W);
  if (!lu.isInvertible()) throw std::domain_error("(A6, B6) is not controllable: no Frobenius form");
  FrobeniusForm f;
  // x1 = t1·q with t1 the last row of W⁻¹; x_{k+1} = x_k' = t1 A^k q.
  Eigen::Matrix<double, 1, 6> t = lu.inverse().row(5);
  for (int k = 0; k < 6; ++k) {
    f.G_inv.row(k) = t;
    t = t * lin.A;
  }
  f.G = f.G_inv.inverse();
  f.char_poly = characteristic_polynomial(lin.A);
  f.D = Matrix6::Zero();
  f.D.topRightCorner<5, 5>().setIdentity();
  f.D.row(5) = -f.char_poly.head<6>().transpose();
  f.b = Vector6::Zero();
  f.b[5] = 1.0;
  return f;
}

}  // namespace segway
