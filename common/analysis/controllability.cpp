#include "analysis/controllability.h"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace segway {

namespace {
std::string eigenvalue_text(std::complex<double> l) {
  std::ostringstream s;
  s.precision(4);
  s << l.real();
  if (l.imag() != 0) s << " ± " << std::abs(l.imag()) << "i";
  return s.str();
}

/// The region of two unstable modes i, j (a real pair, or a conjugate pair) of A, whose left
/// eigenvectors are the columns of V. Sets out.region or out.region_reason.
void build_two_mode_region(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& B,
                           double u0, Eigen::Index phi1_index, Eigen::Index omega1_index, const Eigen::MatrixXcd& V,
                           Eigen::Index i, Eigen::Index j, ControllabilityAnalysis& out) {
  const std::complex<double> li = out.eigenvalues[i], lj = out.eigenvalues[j];
  const double b_scale = B.norm();
  const bool pair = li.imag() != 0.0;
  // E0 with E0·A = Λ0·E0: two real left eigenvectors, or the real and imaginary parts of one
  // complex v (Aᵀv = λv gives Aᵀv_r = σv_r − ωv_i, Aᵀv_i = ωv_r + σv_i).
  Eigen::MatrixXd E0(2, A.cols());
  if (pair) {
    const Eigen::Index k = li.imag() > 0 ? i : j;
    const Eigen::VectorXcd v = V.col(k);
    if (std::abs(v.dot(B.cast<std::complex<double>>())) <= 1e-9 * v.norm() * b_scale) {
      out.region_reason = "the unstable pair " + eigenvalue_text(li) + " 1/s is not controllable (e·B = 0)";
      return;
    }
    E0.row(0) = v.real().transpose();
    E0.row(1) = v.imag().transpose();
  } else {
    for (const auto& [row, k] : {std::pair{0, i}, std::pair{1, j}}) {
      const Eigen::VectorXd v = V.col(k).real();
      if (std::abs(v.dot(B)) <= 1e-9 * v.norm() * b_scale) {
        out.region_reason =
            "the unstable eigenvalue " + eigenvalue_text(out.eigenvalues[k]) + " 1/s is not controllable (e·B = 0)";
        return;
      }
      E0.row(row) = v.transpose();
    }
  }
  // Orthonormal rows spanning the same subspace: E0ᵀ = QR, E = Qᵀ, Λ = E A Eᵀ.
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(E0.transpose());
  const Eigen::MatrixXd R = qr.matrixQR().topRows(2).triangularView<Eigen::Upper>();
  if (std::abs(R(1, 1)) < 1e-8 * std::abs(R(0, 0))) {
    out.region_reason = "the two unstable eigenvalues " + eigenvalue_text(li) + " and " + eigenvalue_text(lj) +
                        " share an eigenvector (a repeated eigenvalue): not supported";
    return;
  }
  const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(A.cols(), 2);
  const Eigen::MatrixXd E = Q.transpose();
  const Eigen::Matrix2d Lambda = E * A * E.transpose();
  if ((E * A - Lambda * E).norm() > 1e-7 * (1.0 + A.norm()))
    throw std::logic_error("controllability: the unstable left subspace is not invariant");
  ControllabilityRegion r;
  r.modes = 2;
  r.unstable_eigenvalues = {li, lj};
  if (r.unstable_eigenvalues[0].real() > r.unstable_eigenvalues[1].real())
    std::swap(r.unstable_eigenvalues[0], r.unstable_eigenvalues[1]);
  if (pair && r.unstable_eigenvalues[0].imag() < 0) std::swap(r.unstable_eigenvalues[0], r.unstable_eigenvalues[1]);
  r.e1 = E.row(0).transpose();
  r.e2 = E.row(1).transpose();
  try {
    r.plane.emplace(Lambda, E * B, u0);
  } catch (const std::invalid_argument& e) {
    out.region_reason = e.what();
    return;
  }
  auto extent = [&](Eigen::Index index) {
    const double g = r.plane->gauge(Eigen::Vector2d(r.e1[index], r.e2[index]));
    return g > 0 ? 1.0 / g : std::numeric_limits<double>::infinity();
  };
  r.limit_angle = extent(phi1_index);
  r.limit_rate = extent(omega1_index);
  const double det = r.e1[phi1_index] * r.e2[omega1_index] - r.e1[omega1_index] * r.e2[phi1_index];
  r.area_phi1_omega1 = det != 0 ? r.plane->area() / std::abs(det) : std::numeric_limits<double>::infinity();
  out.region = std::move(r);
}
}  // namespace

ControllabilityRegion ControllabilityRegion::from_strip(const ControllabilityStrip& strip) {
  ControllabilityRegion r;
  r.modes = 1;
  r.unstable_eigenvalues = {strip.lambda1};
  r.e1 = strip.e;
  r.bound = strip.bound;
  r.limit_angle = strip.limit_angle;
  r.limit_rate = strip.limit_rate;
  return r;
}

ControllabilityStrip::operator ControllabilityRegion() const { return ControllabilityRegion::from_strip(*this); }

ControllabilityRegion ControllabilityRegion::seen_from(const SteadyMotion& m) const {
  if (e1.size() != 6) throw std::invalid_argument("seen_from: needs the 6-state segway's region");
  ControllabilityRegion r = *this;
  r.offset = m.state();
  r.bias = m.bias_voltage;
  r.limit_angle = sided_limit_angles(r).narrow();
  return r;
}

SidedLimitAngles sided_limit_angles(const ControllabilityRegion& region) {
  const Eigen::Index n = region.e1.size();
  if (n != 6) throw std::invalid_argument("sided_limit_angles: needs the 6-state segway's region");
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  SidedLimitAngles s;
  if (!(region.margin(zero) < 1.0)) return s;  // the steady motion itself cannot be held
  auto side = [&](double sign) {
    Eigen::VectorXd q = zero;
    auto m = [&](double phi1) {
      q[kPhi1] = sign * phi1;
      return region.margin(q);
    };
    // The margin is convex along the ray (a gauge, or |affine|) and < 1 at 0: one crossing.
    double lo = 0, hi = 0.01;
    while (m(hi) < 1.0) {
      lo = hi;
      hi *= 2;
      if (hi > 1e3) return std::numeric_limits<double>::infinity();
    }
    for (int i = 0; i < 200 && hi - lo > 1e-14 * hi; ++i) {
      const double mid = 0.5 * (lo + hi);
      (m(mid) < 1.0 ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
  };
  s.positive = side(1.0);
  s.negative = side(-1.0);
  return s;
}

double speed_for_limit_angle(const ControllabilityRegion& region, const SegwayParams& p, double min_angle) {
  auto narrow_at = [&](double v) { return sided_limit_angles(region.seen_from(steady_motion(p, v))).narrow(); };
  if (!(narrow_at(0.0) >= min_angle)) return 0.0;  // even at rest: it may stand, not drive
  double lo = 0, hi = max_steady_speed(p);
  if (!std::isfinite(hi)) hi = 1e3;
  for (int i = 0; i < 100 && hi - lo > 1e-12; ++i) {
    const double mid = 0.5 * (lo + hi);
    (narrow_at(mid) >= min_angle ? lo : hi) = mid;
  }
  return lo;
}

ControllabilityAnalysis analyze_controllability(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                                const Eigen::Ref<const Eigen::VectorXd>& B, double u0,
                                                Eigen::Index phi1_index, Eigen::Index omega1_index,
                                                double tolerance) {
  ControllabilityAnalysis out;
  // Left eigenvectors of A are right eigenvectors of Aᵀ.
  Eigen::EigenSolver<Eigen::MatrixXd> es(A.transpose(), true);
  out.eigenvalues = es.eigenvalues();
  // The cyclic φ0 gives a zero eigenvalue that rounding can push to ±ε‖A‖.
  tolerance = std::max(tolerance, 1e-10 * A.norm());
  std::vector<Eigen::Index> unstable_modes;
  for (Eigen::Index i = 0; i < out.eigenvalues.size(); ++i) {
    if (out.eigenvalues[i].real() > tolerance) {
      ++out.unstable_count;
      unstable_modes.push_back(i);
    }
  }
  if (out.unstable_count == 2)
    build_two_mode_region(A, B, u0, phi1_index, omega1_index, es.eigenvectors(), unstable_modes[0], unstable_modes[1],
                          out);
  if (out.unstable_count != 1) {
    const std::string count = std::to_string(out.unstable_count) + " unstable eigenvalues";
    out.reason = count + ": the strip |e·q| < u0|β|/λ1 needs exactly one";
    if (out.unstable_count != 2) {
      std::string modes;
      for (const Eigen::Index k : unstable_modes)
        modes += (modes.empty() ? " (" : ", ") + eigenvalue_text(out.eigenvalues[k]);
      out.region_reason =
          count + modes + (modes.empty() ? "" : " 1/s)") + ": the null-controllable region is computed for one or two";
    }
    return out;
  }
  const Eigen::Index unstable = unstable_modes.front();
  const std::complex<double> lambda = out.eigenvalues[unstable];
  if (std::abs(lambda.imag()) > tolerance) {
    out.reason = "the unstable eigenvalue is complex";
    out.region_reason = out.reason;
    return out;
  }
  ControllabilityStrip s;
  s.lambda1 = lambda.real();
  s.e = es.eigenvectors().col(unstable).real().normalized();
  s.beta = s.e.dot(B);
  if (s.beta < 0) {
    s.e = -s.e;
    s.beta = -s.beta;
  }
  if (s.beta <= tolerance) {
    out.reason = "the unstable mode is not controllable (e·B = 0)";
    out.region_reason = "the unstable eigenvalue " + eigenvalue_text(lambda) + " 1/s is not controllable (e·B = 0)";
    return out;
  }
  s.bound = u0 * s.beta / s.lambda1;
  s.limit_angle = s.bound / std::abs(s.e[phi1_index]);
  s.limit_rate = s.bound / std::abs(s.e[omega1_index]);
  out.strip = s;
  out.region = ControllabilityRegion::from_strip(s);
  return out;
}

ControllabilityAnalysis analyze_controllability(const SegwayModel& model) {
  const LinearModel lin = linearize(model);
  return analyze_controllability(lin.A, lin.B, model.params().motor.u0, kPhi1, kOmega1);
}

ControllabilityAnalysis analyze_rigid_pendulum(const SegwayParams& params) {
  Eigen::MatrixXd A;
  Eigen::VectorXd B;
  linearize_rigid(params, A, B);
  return analyze_controllability(A, B, params.motor.u0, 1, 3);
}

ControllabilityAnalysis analyze_stiff_limit(const SegwayParams& params) {
  SegwayParams p = params;
  p.c0 = kStiffLimitC0;
  return analyze_controllability(SegwayModel(p));
}

}  // namespace segway
