#include "control/maxdoa.h"

#include <cmath>
#include <stdexcept>

namespace segway {

void check_maxdoa_spec(const MaxDoaSpec& spec, double u0) {
  if (!(std::isfinite(spec.unstable_rate) && spec.unstable_rate > 0))
    throw std::invalid_argument("maxdoa: unstable_rate must be > 0");
  if (!(std::isfinite(spec.wheel_rate) && spec.wheel_rate > 0))
    throw std::invalid_argument("maxdoa: wheel_rate must be > 0");
  if (!(spec.wheel_authority > 0 && spec.wheel_authority < 1))
    throw std::invalid_argument("maxdoa: wheel_authority must be in (0, 1)");
  if (!(std::isfinite(spec.catch_rate) && spec.catch_rate > 0))
    throw std::invalid_argument("maxdoa: catch_rate must be > 0");
  if (!(std::isfinite(u0) && u0 > 0)) throw std::invalid_argument("maxdoa: u0 must be > 0");
}

WheelLoop wheel_loop(const LinearModel& lin, const Vector6& outer, const MaxDoaSpec& spec, double u0) {
  const Matrix6 A1 = lin.A - lin.B * outer.transpose();
  const Eigen::EigenSolver<Matrix6> es(A1.transpose(), true);
  int zero = 0;
  for (int i = 1; i < 6; ++i)
    if (std::abs(es.eigenvalues()[i]) < std::abs(es.eigenvalues()[zero])) zero = i;
  if (std::abs(es.eigenvalues()[zero]) > 1e-6 * (1.0 + A1.norm()) || std::abs(es.eigenvectors().col(zero).imag().norm()) > 1e-9)
    throw std::domain_error("maxdoa: the plant has no zero (wheel) mode to place");
  WheelLoop w;
  w.w = es.eigenvectors().col(zero).real().normalized();
  double beta_w = w.w.dot(lin.B);
  if (beta_w < 0) {
    w.w = -w.w;
    beta_w = -beta_w;
  }
  if (beta_w < 1e-9) throw std::domain_error("maxdoa: the wheel mode is not controllable");
  w.k_w = spec.wheel_rate / beta_w;
  w.inner_limit = spec.wheel_authority * u0;
  return w;
}

MaxDoaLaw::MaxDoaLaw(const LinearModel& lin, const ControllabilityStrip& strip, double u0, const MaxDoaSpec& spec,
                     bool saturate)
    : u0_(u0), saturate_(saturate) {
  check_maxdoa_spec(spec, u0);
  if (strip.e.size() != 6 || !(strip.beta > 0) || !(strip.lambda1 > 0))
    throw std::domain_error("maxdoa: needs the strip of exactly one real unstable eigenvalue");
  e_ = strip.e;
  k_z_ = (strip.lambda1 + spec.unstable_rate) / strip.beta;
  // A1 = A − B k_z eᵀ keeps every left eigenvector of A but e, and moves λ1 to −α.
  wheel_ = wheel_loop(lin, k_z_ * e_, spec, u0);
}

}  // namespace segway
