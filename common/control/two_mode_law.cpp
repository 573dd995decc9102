#include "control/two_mode_law.h"

#include <cmath>
#include <stdexcept>
#include <vector>

namespace segway {

TwoModeLaw::TwoModeLaw(const LinearModel& lin, double u0, const MaxDoaSpec& spec, bool saturate)
    : u0_(u0), saturate_(saturate) {
  if (!(std::isfinite(spec.unstable_rate) && spec.unstable_rate > 0))
    throw std::invalid_argument("maxdoa: unstable_rate must be > 0");
  if (!(std::isfinite(spec.wheel_rate) && spec.wheel_rate > 0))
    throw std::invalid_argument("maxdoa: wheel_rate must be > 0");
  if (!(spec.wheel_authority > 0 && spec.wheel_authority < 1))
    throw std::invalid_argument("maxdoa: wheel_authority must be in (0, 1)");
  if (!(std::isfinite(u0) && u0 > 0)) throw std::invalid_argument("maxdoa: u0 must be > 0");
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
  const Matrix6 A1 = lin.A - lin.B * outer_.transpose();
  const Eigen::EigenSolver<Matrix6> es(A1.transpose(), true);
  int zero = 0;
  for (int i = 1; i < 6; ++i)
    if (std::abs(es.eigenvalues()[i]) < std::abs(es.eigenvalues()[zero])) zero = i;
  if (std::abs(es.eigenvalues()[zero]) > 1e-6 * (1.0 + A1.norm()) || es.eigenvectors().col(zero).imag().norm() > 1e-9)
    throw std::domain_error("maxdoa: the plant has no zero (wheel) mode to place");
  w_ = es.eigenvectors().col(zero).real().normalized();
  double beta_w = w_.dot(lin.B);
  if (beta_w < 0) {
    w_ = -w_;
    beta_w = -beta_w;
  }
  if (beta_w < 1e-9) throw std::domain_error("maxdoa: the wheel mode is not controllable");
  k_w_ = spec.wheel_rate / beta_w;
  inner_limit_ = spec.wheel_authority * u0;
}

}  // namespace segway
