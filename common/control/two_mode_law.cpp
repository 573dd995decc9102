#include "control/two_mode_law.h"

#include "analysis/lyapunov.h"

#include <algorithm>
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
  E.row(0) = e0.real().transpose();
  if (std::abs(left.eigenvalues()[unstable[0]].imag()) > tol)  // a complex pair: its real and imaginary parts
    E.row(1) = e0.imag().transpose();
  else
    E.row(1) = left.eigenvectors().col(unstable[1]).real().transpose();
  for (int r = 0; r < 2; ++r) E.row(r).normalize();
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
  // Near upright the placed loop, unsaturated: its Lyapunov ellipse zᵀP_p z ≤ c_p inside
  // |k z| ≤ (1 − δ)u0, the room the wheel loop leaves; near_P_ = P_p/c_p, so the ellipse is ≤ 1.
  const Eigen::Matrix2d placed = Lambda - beta * k;
  const Eigen::Matrix2d Pp = solve_lyapunov(placed, Eigen::Matrix2d::Identity());
  near_P_ = Pp * ((k * Pp.inverse() * k.transpose())(0, 0) / std::pow((1.0 - spec.wheel_authority) * u0, 2));
  E_ = E;
  // Far from it the minimum-energy gain F0 = βᵀX⁻¹, ΛX + XΛᵀ = ββᵀ (X > 0 as −Λ is Hurwitz), times
  // κ: the closed loop's characteristic polynomial is s² + (2κ − 1)·tr Λ·s + det Λ (κ = 1 mirrors
  // Λ's eigenvalues), so κ_c puts its slower root at −σ; its basin grows toward the region as κ
  // does. With P = X⁻¹, V = zᵀPz has V' = (βᵀPz)² − 2(βᵀPz)·sat(κβᵀPz) < 0 wherever
  // |βᵀPz| < 2u0, for any κ > 1/2: on that level κ may fall to 1 (faster) without losing V.
  const Eigen::Matrix2d X = solve_lyapunov(-Lambda.transpose(), beta * beta.transpose());
  const double sigma = spec.catch_rate;
  // At least 1: a σ faster than Λ's own rates would ask for less than the mirror.
  catch_gain_ = std::max(1.0, 0.5 * ((sigma * sigma + Lambda.determinant()) / (Lambda.trace() * sigma) + 1.0));
  const Eigen::Matrix2d P = X.inverse();
  far_ = (beta.transpose() * P * E).transpose();  // F0; κ(z) scales it
  // P/c*, c* = 4((1 − δ)u0)²/βᵀPβ: the level on which V falls for any κ > 1/2 is 1.
  far_P_ = P * (beta.dot(P * beta) / (4.0 * std::pow((1.0 - spec.wheel_authority) * u0, 2)));
  // The wheel's zero mode on A1 = A − B K_z, as in maxdoa.
  wheel_ = wheel_loop(lin, outer_, spec, u0);
}

}  // namespace segway
