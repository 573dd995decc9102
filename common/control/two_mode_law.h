#pragma once
/// @file
/// maxdoa for a plant with two unstable modes (a rider heavier than ~57 kg, or a joint
/// softer than ~88 N·m/rad, on the paper's machine): the same modal design, with the outer
/// loop on the two-dimensional unstable modal subsystem (docs/controllers.md, "Two unstable
/// modes").
///
/// The rows of E (2×6) span the left invariant subspace of A for its two unstable
/// eigenvalues (two real left eigenvectors, or the real and imaginary parts of a complex
/// one), so z = E q obeys z' = Λ z + β u with Λ = E A Eᵀ(E Eᵀ)⁻¹ and β = E B. The outer gain
/// k (1×2, Ackermann) places Λ − β k at {−α, −α/2}; K_z = k E moves only those two
/// eigenvalues (every right eigenvector of the others is annihilated by E). The wheel's zero
/// mode then gets what is left through the inner saturation, exactly as in maxdoa.
///
/// That placed gain holds near upright only (inside its Lyapunov ellipse in z). Far from it
/// the law catches with κ·βᵀX⁻¹·z, X the reverse-time controllability Gramian of (Λ, β): the
/// gain of Hu, Lin & Qiu (IEEE TAC 2001) whose saturated basin tends to the whole
/// null-controllable region as κ grows; κ_c is set by the slower closed-loop rate σ
/// (catch_rate), and scheduled down to 1 nearer upright on V = zᵀX⁻¹z, which falls for any
/// κ > 1/2 on its level 4u0²(1 − δ)²/βᵀX⁻¹β, and up beyond it as V^0.3 toward the region's
/// edge. Between one and two times the placed ellipse's level the placed and the catching
/// gains are blended.

#include <Eigen/Dense>
#include <algorithm>

#include "analysis/linearization.h"
#include "control/control_law.h"
#include "control/controller_spec.h"
#include "control/maxdoa.h"

namespace segway {

class TwoModeLaw final : public ControlLaw {
 public:
  /// @throws std::invalid_argument on a parameter out of range; std::domain_error when the
  ///         plant has not exactly two unstable eigenvalues, they are not controllable, or
  ///         there is no zero (wheel) mode to place.
  TwoModeLaw(const LinearModel& lin, double u0, const MaxDoaSpec& spec, bool saturate);

  double voltage(const Vector6& x) const noexcept override {
    const double inner = saturate(wheel_.k_w * wheel_.w.dot(x), wheel_.inner_limit);
    // The placed gain inside its ellipse, the catching gain κ(z)·F0 beyond twice its level,
    // and in between a blend, so that the law is continuous. κ(z) rises from 1 to κ_c with
    // V = zᵀPz (P = X⁻¹), and beyond as V^0.3: fast near upright, the whole catch far from it.
    const Eigen::Vector2d z = E_ * x;
    const double s = std::clamp(z.dot(near_P_ * z) - 1.0, 0.0, 1.0);
    const double v = z.dot(far_P_ * z);
    const double r = std::clamp((v - kR0) / (1.0 - kR0), 0.0, 1.0);
    const double kappa = (1.0 + (catch_gain_ - 1.0) * r) * (v > 1.0 ? std::pow(v, kEdgeGrowth) : 1.0);
    const double u = -((1.0 - s) * outer_.dot(x) + s * kappa * far_.dot(x)) - inner;
    return saturate_ ? segway::saturate(u, u0_) : u;
  }

  /// The unsaturated law near upright as u = −K q.
  Eigen::Matrix<double, 1, 6> linear_gain() const { return outer_.transpose() + wheel_.k_w * wheel_.w.transpose(); }
  /// The catching law's gain far from upright, −far_gain()·q, and its multiple κ_c of the
  /// minimum-energy gain F0.
  Eigen::Matrix<double, 1, 6> far_gain() const { return catch_gain_ * far_.transpose(); }
  double catch_gain() const { return catch_gain_; }

 private:
  Vector6 outer_, far_;
  WheelLoop wheel_;
  Eigen::Matrix<double, 2, 6> E_;
  Eigen::Matrix2d near_P_, far_P_;  ///< each scaled so that its level of interest is 1
  /// κ is 1 (Λ's eigenvalues mirrored) below a quarter of the level on which V falls for any
  /// κ > 1/2, and κ_c from that level on.
  static constexpr double kR0 = 0.25;
  /// Beyond that level κ grows further, as V^0.3, toward the region's edge, where a higher
  /// gain catches more (0, 0.3, 0.5 and 1 tried: docs/controllers.md).
  static constexpr double kEdgeGrowth = 0.3;
  double catch_gain_ = 1, u0_ = 0;
  bool saturate_ = true;
};

}  // namespace segway
