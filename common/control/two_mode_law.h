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

#include <Eigen/Dense>

#include "analysis/linearization.h"
#include "control/control_law.h"
#include "control/controller_spec.h"

namespace segway {

class TwoModeLaw final : public ControlLaw {
 public:
  /// @throws std::invalid_argument on a parameter out of range; std::domain_error when the
  ///         plant has not exactly two unstable eigenvalues, they are not controllable, or
  ///         there is no zero (wheel) mode to place.
  TwoModeLaw(const LinearModel& lin, double u0, const MaxDoaSpec& spec, bool saturate);

  double voltage(const Vector6& x) const noexcept override {
    const double inner = saturate(k_w_ * w_.dot(x), inner_limit_);
    const double u = -outer_.dot(x) - inner;
    return saturate_ ? segway::saturate(u, u0_) : u;
  }

  /// The unsaturated law as u = −K q.
  Eigen::Matrix<double, 1, 6> linear_gain() const { return outer_.transpose() + k_w_ * w_.transpose(); }
  /// The unstable eigenvalues (real parts first if a complex pair).
  const Eigen::Vector2cd& unstable_eigenvalues() const { return unstable_; }

 private:
  Vector6 outer_, w_;
  Eigen::Vector2cd unstable_;
  double k_w_ = 0, inner_limit_ = 0, u0_ = 0;
  bool saturate_ = true;
};

}  // namespace segway
