#include "control/two_mode_law.h"

#include "control/maxdoa.h"

#include <cmath>
#include <stdexcept>
#include <vector>

namespace segway {

TwoModeLaw::TwoModeLaw(const LinearModel& lin, double u0, const MaxDoaSpec& spec, bool saturate)
    : u0_(u0), saturate_(saturate) {
  check_maxdoa_spec(spec, u0);
  const Eigen::EigenSolver<Matrix6> left(lin.A.transpose(), true);
  const double tol = 1e-9 * (1.0 + lin.A.norm());
  std::vector<int> unstable;
  for (int i = 0; i < 6; ++i)
    if (left.eigenvalues()[i].real() > tol) unstable.push_back(i);
  if (unstable.size() != 2)
    throw std::domain_error("maxdoa: the two-mode design needs exactly two unstable eigenvalues, the plant has " +
                            std::to_string(unstable.size()));
  Eigen::Matrix<double, 2, 6> E;
  const Eigen::VectorXcd e0 = left.eigenvectors().col(unstable[0]);
  if (std::abs(left.eigenvalues()[unstable[0]].imag()) > tol) {  // a complex pair: its real and imaginary parts
    E.row(0) = e0.real().transpose();
    E.row(1) = e0.imag().transpose();
  } else {
    E.row(0) = e0.real().transpose();
    E.row(1) = left.eigenvectors().col(unstable[1]).real().transpose();
  }
  for (int r = 0; r < 2; ++r) E.row(r).normalize();
  unstable_ << left.eigenvalues()[unstable[0]], left.eigenvalues()[unstable[1]];
  const Eigen::Matrix2d Lambda = E * lin.A * E.transpose() * (E * E.transpose()).inverse();
  const Eigen::Vector2d beta = E * lin.B;
  Eigen::Matrix2d C;
  C << beta, Lambda * beta;
  if (std::abs(C.determinant()) < 1e-12 * (1.0 + C.norm() * C.norm()))
    throw std::domain_error("maxdoa: the two unstable modes are not controllable by the voltage");
  // Ackermann: k = [0 1] C⁻¹ p(Λ), p(s) = (s + α)(s + α/2).
  const double a1 = spec.unstable_rate, a2 = 0.5 * spec.unstable_rate;
  const Eigen::Matrix2d p = Lambda * Lambda + (a1 + a2) * Lambda + a1 * a2 * Eigen::Matrix2d::Identity();
  const Eigen::RowVector2d k = Eigen::RowVector2d(0.0, 1.0) * C.inverse() * p;
  outer_ = (k * E).transpose();
  // The wheel's zero mode on A1 = A − B K_z, as in maxdoa.
  const WheelLoop wl = wheel_loop(lin, outer_, spec, u0);
  w_ = wl.w;
  k_w_ = wl.k_w;
  inner_limit_ = wl.inner_limit;
}

}  // namespace segway
