#pragma once
/// @file
/// The bounded-voltage modal law ("maxdoa"): the voltage goes first to the unstable modal
/// coordinate z = e·q, whose recoverable set under |u| ≤ u0 is exactly the strip
/// |z| < u0β/λ1; the wheel's zero mode gets what is left through an inner saturation.
/// Derivation: docs/controllers.md.

#include <Eigen/Dense>

#include "analysis/controllability.h"
#include "control/control_law.h"
#include "control/controller_spec.h"

namespace segway {

/// @throws std::invalid_argument naming the maxdoa parameter out of range (or u0 ≤ 0).
void check_maxdoa_spec(const MaxDoaSpec& spec, double u0);

/// The inner loop of maxdoa, for any outer gain: e_w the left eigenvector of A − B·outerᵀ for
/// its zero eigenvalue (the wheel's cyclic φ0), k_w = ε/(e_w·B), the cap δ·u0.
struct WheelLoop {
  Vector6 w;
  double k_w = 0, inner_limit = 0;
};
/// @throws std::domain_error when there is no zero mode, or it is not controllable.
WheelLoop wheel_loop(const LinearModel& lin, const Vector6& outer, const MaxDoaSpec& spec, double u0);

/// @f[ u = \mathrm{sat}_{u_0}\!\left( -k_z\, z - \mathrm{sat}_{\delta u_0}(k_w\, w) \right),
///     \quad z = e \cdot q,\ k_z = (\lambda_1 + \alpha)/\beta,\ w = e_w \cdot q,\ k_w = \varepsilon/\beta_w @f]
/// e is the left eigenvector of A for λ1 (β = e·B), e_w the left eigenvector of
/// A − B k_z eᵀ for its zero eigenvalue (the wheel's cyclic φ0, β_w = e_w·B). Unsaturated,
/// the closed loop has the eigenvalues of A with λ1 moved to −α and 0 moved to −ε; the other
/// four (stable) are left where the plant has them, so no authority is spent on them.
class MaxDoaLaw final : public ControlLaw {
 public:
  /// @throws std::invalid_argument on a parameter out of range; std::domain_error when the
  ///         plant has not exactly one unstable eigenvalue or no zero mode to place.
  MaxDoaLaw(const LinearModel& lin, const ControllabilityStrip& strip, double u0, const MaxDoaSpec& spec,
            bool saturate);

  double voltage(const Vector6& x) const noexcept override {
    const double inner = saturate(wheel_.k_w * wheel_.w.dot(x), wheel_.inner_limit);
    const double u = -k_z_ * e_.dot(x) - inner;
    return saturate_ ? segway::saturate(u, u0_) : u;
  }

  /// The unsaturated law as u = −K q.
  Eigen::Matrix<double, 1, 6> linear_gain() const { return k_z_ * e_.transpose() + wheel_.k_w * wheel_.w.transpose(); }

 private:
  Vector6 e_;
  WheelLoop wheel_;
  double k_z_ = 0, u0_ = 0;
  bool saturate_ = true;
};

}  // namespace segway
