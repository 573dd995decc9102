#include "analysis/envelope.h"

#include <cmath>

namespace segway {

bool recovers_under_full_voltage(const SegwayModel& model, const ControllabilityStrip& strip, const Vector6& x0,
                                 const RecoveryTest& test) noexcept {
  if (!x0.allFinite() || strip.e.size() != 6) return false;
  const double u = strip.e.dot(x0) >= 0 ? -model.params().motor.u0 : model.params().motor.u0;
  Vector6 x = x0;
  const double h = test.step;
  const int steps = int(std::ceil(test.horizon / h));
  for (int k = 0; k <= steps; ++k) {
    if (strip.margin(x) < test.target) return true;
    if (std::abs(x[kPhi1]) > test.fall_angle || std::abs(x[kPhi2]) > test.fall_angle || !x.allFinite()) return false;
    const Vector6 k1 = model.derivative(x, u);
    const Vector6 k2 = model.derivative(x + 0.5 * h * k1, u);
    const Vector6 k3 = model.derivative(x + 0.5 * h * k2, u);
    const Vector6 k4 = model.derivative(x + h * k3, u);
    x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  return false;
}

}  // namespace segway
