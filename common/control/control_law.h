#pragma once
/// @file
/// Control laws that map a measured state to a voltage. The controller service and the
/// basin analysis use the same objects, so what is analysed is what runs.

#include "model/segway_model.h"

namespace segway {

/// A control law. voltage() runs on the control path: it must be allocation-free, lock-free
/// and must not throw.
class ControlLaw {
 public:
  virtual ~ControlLaw() = default;
  /// The voltage to apply for state x; already within |u| ≤ u0 when the law saturates.
  virtual double voltage(const Vector6& x) const noexcept = 0;
};

/// u = −K·q, optionally saturated to |u| ≤ u0 (eq. 6).
class LinearStateFeedback final : public ControlLaw {
 public:
  /// @param saturate  false for the paper's Fig. 4 ("without the restrictions on the control").
  /// @throws std::invalid_argument on a non-finite gain or u0 ≤ 0 when saturating.
  LinearStateFeedback(const Eigen::Matrix<double, 1, 6>& K, double u0, bool saturate);

  double voltage(const Vector6& x) const noexcept override {
    const double u = -K_.dot(x.transpose());
    return saturate_ ? segway::saturate(u, u0_) : u;
  }

 private:
  Eigen::Matrix<double, 1, 6> K_;
  double u0_;
  bool saturate_;
};

}  // namespace segway
