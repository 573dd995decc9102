#include "analysis/null_controllable.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace segway {
namespace {
double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }
}  // namespace

NullControllableRegion2::NullControllableRegion2(const Eigen::Matrix2d& Lambda, const Eigen::Vector2d& b, double u0,
                                                 double tolerance)
    : Lambda_(Lambda), b_(b), u0_(u0) {
  if (!(std::isfinite(u0) && u0 > 0)) throw std::invalid_argument("null-controllable region: u0 must be > 0");
  if (!Lambda.allFinite() || !b.allFinite()) throw std::invalid_argument("null-controllable region: Λ and b must be finite");
  if (!(tolerance > 0 && tolerance < 1e-2)) throw std::invalid_argument("null-controllable region: tolerance must be in (0, 0.01)");
  mean_ = 0.5 * Lambda.trace();
  delta_ = mean_ * mean_ - Lambda.determinant();  // Λ = mean·I + N, N² = delta·I
  complex_ = delta_ < 0;
  std::ostringstream eig;
  if (complex_) eig << mean_ << " ± " << std::sqrt(-delta_) << "i";
  else eig << mean_ - std::sqrt(delta_) << " and " << mean_ + std::sqrt(delta_);
  slow_rate_ = complex_ ? mean_ : mean_ - std::sqrt(delta_);
  if (!(slow_rate_ > 0))
    throw std::invalid_argument("null-controllable region: both eigenvalues of Λ must have Re > 0 (they are " +
                                eig.str() + ")");
  const double ctrl = cross(b, Lambda * b);
  if (!(std::abs(ctrl) > 1e-12 * b.squaredNorm() * (1.0 + Lambda.norm())) || b.squaredNorm() == 0.0)
    throw std::invalid_argument("null-controllable region: (Λ, b) is not controllable (eigenvalues " + eig.str() +
                                "): an unstable mode gets no input");
  Lambda_inv_ = Lambda.inverse();
  if (complex_) {
    period_ = std::numbers::pi / std::sqrt(-delta_);
    periodic_factor_ = 2.0 / (1.0 - std::exp(-mean_ * period_));
  }

  // The half boundary s ∈ [0, 1) from −p_end towards p_end, refined where the chord leaves the curve.
  const Eigen::Vector2d start = half_boundary(0.0);
  const double scale = start.norm();
  std::vector<double> params;
  const int initial = 64;
  auto refine = [&](auto&& self, double sa, const Eigen::Vector2d& pa, double sb, const Eigen::Vector2d& pb,
                    int depth) -> void {
    const double sm = 0.5 * (sa + sb);
    const Eigen::Vector2d pm = half_boundary(sm);
    const Eigen::Vector2d chord = pb - pa;
    const double dev = chord.norm() > 0 ? std::abs(cross(chord, pm - pa)) / chord.norm() : (pm - pa).norm();
    if (dev > tolerance * scale && depth < 40) {
      self(self, sa, pa, sm, pm, depth + 1);
      params.push_back(sm);
      self(self, sm, pm, sb, pb, depth + 1);
    }
  };
  for (int k = 0; k < initial; ++k) {
    const double sa = double(k) / initial, sb = double(k + 1) / initial;
    params.push_back(sa);
    refine(refine, sa, half_boundary(sa), sb, half_boundary(sb), 0);
  }
  std::vector<Eigen::Vector2d> v;
  v.reserve(2 * params.size());
  for (double s : params) v.push_back(half_boundary(s));
  for (double s : params) v.push_back(-half_boundary(s));
  double twice_area = 0;
  for (std::size_t k = 0; k < v.size(); ++k) twice_area += cross(v[k], v[(k + 1) % v.size()]);
  if (twice_area < 0) {
    std::reverse(v.begin(), v.end());
    twice_area = -twice_area;
  }
  area_ = 0.5 * twice_area;
  // Start at the smallest polar angle so that the angles increase around the polygon.
  std::vector<double> ang(v.size());
  for (std::size_t k = 0; k < v.size(); ++k) ang[k] = std::atan2(v[k].y(), v[k].x());
  const auto first = std::size_t(std::min_element(ang.begin(), ang.end()) - ang.begin());
  std::rotate(v.begin(), v.begin() + std::ptrdiff_t(first), v.end());
  std::rotate(ang.begin(), ang.begin() + std::ptrdiff_t(first), ang.end());
  vertices_ = std::move(v);
  angles_ = std::move(ang);
  normals_.resize(vertices_.size());
  for (std::size_t k = 0; k < vertices_.size(); ++k) {
    const Eigen::Vector2d& a = vertices_[k];
    const Eigen::Vector2d d = vertices_[(k + 1) % vertices_.size()] - a;
    Eigen::Vector2d n(d.y(), -d.x());
    const double offset = n.dot(a);
    if (!(offset > 0) || (k + 1 < vertices_.size() && !(angles_[k + 1] > angles_[k])))
      throw std::logic_error("null-controllable region: the traced boundary is not convex around 0");
    normals_[k] = n / offset;
  }
}

Eigen::Matrix2d NullControllableRegion2::exp_neg(double t) const noexcept {
  const Eigen::Matrix2d N = Lambda_ - mean_ * Eigen::Matrix2d::Identity();
  double c, s;  // e^{−Λt} = c·I − s·N
  if (delta_ > 0) {
    const double r = std::sqrt(delta_);
    const double slow = std::exp(-(mean_ - r) * t), fast = std::exp(-(mean_ + r) * t);
    c = 0.5 * (slow + fast);
    s = 0.5 * (slow - fast) / r;
  } else if (delta_ < 0) {
    const double w = std::sqrt(-delta_), decay = std::exp(-mean_ * t);
    c = decay * std::cos(w * t);
    s = decay * std::sin(w * t) / w;
  } else {
    c = std::exp(-mean_ * t);
    s = c * t;
  }
  return c * Eigen::Matrix2d::Identity() - s * N;
}

Eigen::Vector2d NullControllableRegion2::half_boundary(double s) const noexcept {
  if (complex_) {
    // u = +u0 on [0, t0), then the sign alternates every T: t0 = s·T.
    const Eigen::Vector2d x = b_ - periodic_factor_ * (exp_neg(s * period_) * b_);
    return u0_ * (Lambda_inv_ * x);
  }
  // u = +u0 on [0, τ), −u0 after: τ = −ln(1 − s)/λ_slow; s = 1 is τ = ∞.
  if (s >= 1.0) return u0_ * (Lambda_inv_ * b_);
  const double tau = -std::log1p(-s) / slow_rate_;
  return u0_ * (Lambda_inv_ * (b_ - 2.0 * (exp_neg(tau) * b_)));
}

std::size_t NullControllableRegion2::edge_of(const Eigen::Vector2d& z) const noexcept {
  const double theta = std::atan2(z.y(), z.x());
  const auto it = std::upper_bound(angles_.begin(), angles_.end(), theta);
  if (it == angles_.begin()) return angles_.size() - 1;  // between the last vertex and the first
  return std::size_t(it - angles_.begin()) - 1;
}

double NullControllableRegion2::gauge(const Eigen::Vector2d& z) const noexcept {
  if (z.x() == 0.0 && z.y() == 0.0) return 0.0;
  return normals_[edge_of(z)].dot(z);
}

Eigen::Vector2d NullControllableRegion2::gauge_gradient(const Eigen::Vector2d& z) const noexcept {
  if (z.x() == 0.0 && z.y() == 0.0) return Eigen::Vector2d::Zero();
  return normals_[edge_of(z)];
}

double NullControllableRegion2::steepest_input(const Eigen::Vector2d& z) const noexcept {
  return gauge_gradient(z).dot(b_) >= 0 ? -u0_ : u0_;
}

double NullControllableRegion2::support(const Eigen::Vector2d& eta) const noexcept {
  double h = -INFINITY;
  for (const Eigen::Vector2d& v : vertices_) h = std::max(h, eta.dot(v));
  return h;
}

Eigen::Vector2d NullControllableRegion2::extremal_point(const Eigen::Vector2d& eta) const {
  const Eigen::Matrix2d N = Lambda_ - mean_ * Eigen::Matrix2d::Identity();
  // g(t) = η·e^{−Λt}b = e^{−mean·t}(A·C(t) − B·S(t)), A = η·b, B = η·N b.
  const double A = eta.dot(b_), B = eta.dot(N * b_);
  auto g = [&](double t) { return eta.dot(exp_neg(t) * b_); };
  if (complex_) {
    // Zeros of A cos(wt) − (B/w) sin(wt) at wt = atan2(A·w, B) + kπ; the first in (0, π].
    const double w = std::sqrt(-delta_);
    double x = std::atan2(A * w, B);
    while (x <= 0) x += std::numbers::pi;
    while (x > std::numbers::pi) x -= std::numbers::pi;
    const double t0 = x / w;
    const double sign = g(0.5 * t0) >= 0 ? 1.0 : -1.0;
    return sign * u0_ * (Lambda_inv_ * (b_ - periodic_factor_ * (exp_neg(t0) * b_)));
  }
  // Real eigenvalues: at most one zero in (0, ∞).
  double tau = INFINITY;
  if (delta_ > 0) {
    // g(t) = α_slow e^{−λs t} + α_fast e^{−λf t} with α from A, B: C = (e_s + e_f)/2, S = (e_s − e_f)/(2r).
    const double r = std::sqrt(delta_);
    const double a_slow = 0.5 * (A - B / r), a_fast = 0.5 * (A + B / r);
    if (a_slow != 0 && -a_fast / a_slow > 1.0) tau = std::log(-a_fast / a_slow) / (2.0 * r);
  } else if (B != 0 && A / B > 0) {
    tau = A / B;  // g = e^{−mean·t}(A − B t)
  }
  if (!std::isfinite(tau)) {
    const double sign = g(1.0 / slow_rate_) >= 0 ? 1.0 : -1.0;
    return sign * u0_ * (Lambda_inv_ * b_);
  }
  const double sign = g(0.5 * tau) >= 0 ? 1.0 : -1.0;
  return sign * u0_ * (Lambda_inv_ * (b_ - 2.0 * (exp_neg(tau) * b_)));
}

}  // namespace segway
