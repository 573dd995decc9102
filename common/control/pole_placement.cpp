#include "control/pole_placement.h"

#include <cmath>
#include <stdexcept>

namespace segway {

Eigen::Matrix<double, 1, 6> place_poles(const LinearModel& lin, const Eigen::Ref<const Eigen::VectorXcd>& poles) {
  if (poles.size() != 6) throw std::invalid_argument("pole placement needs exactly 6 poles");
  for (Eigen::Index i = 0; i < poles.size(); ++i) {
    if (!std::isfinite(poles[i].real()) || !std::isfinite(poles[i].imag()))
      throw std::invalid_argument("poles must be finite");
    if (poles[i].imag() != 0.0) {
      bool paired = false;
      for (Eigen::Index j = 0; j < poles.size(); ++j)
        paired |= (j != i && std::abs(poles[j] - std::conj(poles[i])) <= 1e-12 * (1.0 + std::abs(poles[i])));
      if (!paired) throw std::invalid_argument("complex poles must come in conjugate pairs");
    }
  }
  // Every complex pole needs its own conjugate partner: the polynomial must be real.
  {
    Eigen::VectorXcd c = Eigen::VectorXcd::Zero(7);
    c[0] = 1.0;
    for (Eigen::Index k = 0; k < 6; ++k) {
      for (Eigen::Index j = k + 1; j > 0; --j) c[j] = c[j - 1] - poles[k] * c[j];
      c[0] = -poles[k] * c[0];
    }
    if (c.imag().cwiseAbs().maxCoeff() > 1e-9 * (1.0 + c.real().cwiseAbs().maxCoeff()))
      throw std::invalid_argument("complex poles must come in conjugate pairs");
  }
  const FrobeniusForm f = frobenius_form(lin);
  const Eigen::VectorXd desired = poly_from_roots(poles);
  const Eigen::Matrix<double, 1, 6> k = (desired.head<6>() - f.char_poly.head<6>()).transpose();
  return k * f.G_inv;
}

Eigen::Matrix<double, 1, 6> place_poles_at(const LinearModel& lin, double lambda0) {
  if (!(std::isfinite(lambda0) && lambda0 > 0.0)) throw std::invalid_argument("lambda0 must be a finite number > 0");
  return place_poles(lin, Eigen::VectorXcd::Constant(6, std::complex<double>(-lambda0, 0.0)));
}

Eigen::VectorXcd closed_loop_eigenvalues(const LinearModel& lin, const Eigen::Matrix<double, 1, 6>& K) {
  const Matrix6 Acl = lin.A - lin.B * K;
  return Eigen::EigenSolver<Matrix6>(Acl, false).eigenvalues();
}

}  // namespace segway
