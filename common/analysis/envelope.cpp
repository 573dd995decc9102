#include "analysis/envelope.h"

#include "model/parameter_box.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace segway {

namespace {
/// Fixed-step RK4 from x0 under voltage(x), held over each step, until margin(x) < target
/// (true) or a fall or the horizon (false).
template <class Margin, class Voltage>
bool recovers_with(const SegwayModel& model, const Vector6& x0, const RecoveryTest& test, Margin&& margin,
                   Voltage&& voltage) noexcept {
  Vector6 x = x0;
  const double h = test.step;
  const int steps = int(std::ceil(test.horizon / h));
  for (int k = 0; k <= steps; ++k) {
    if (margin(x) < test.target) return true;
    if (std::abs(x[kPhi1]) > test.fall_angle || std::abs(x[kPhi2]) > test.fall_angle || !x.allFinite()) return false;
    x = rk4_step(model, x, voltage(x), h);
  }
  return false;
}
}  // namespace

bool recovers_under_full_voltage(const SegwayModel& model, const ControllabilityStrip& strip, const Vector6& x0,
                                 const RecoveryTest& test) noexcept {
  if (!x0.allFinite() || strip.e.size() != 6) return false;
  const double u = strip.e.dot(x0) >= 0 ? -model.params().motor.u0 : model.params().motor.u0;
  return recovers_with(model, x0, test, [&](const Vector6& x) { return strip.margin(x); }, [&](const Vector6&) { return u; });
}

bool recovers_under_full_voltage(const SegwayModel& model, const ControllabilityRegion& region, const Vector6& x0,
                                 const RecoveryTest& test) noexcept {
  if (!x0.allFinite() || region.e1.size() != 6) return false;
  const double u0 = model.params().motor.u0;
  return recovers_with(model, x0, test, [&](const Vector6& x) { return region.margin(x); },
                       [&](const Vector6& x) { return region.steepest_voltage(x, u0); });
}

RecoveryEnvelope::RecoveryEnvelope(const SegwayModel& model, ControllabilityRegion region, RecoveryTest test,
                                   double uncertainty)
    : region_(std::move(region)), test_(test) {
  models_.push_back(model);
  if (!(uncertainty > 0)) return;
  const std::vector<BoxParameter> box = {{"c_u", nullptr, &MotorParams::c_u},
                                         {"c_v", nullptr, &MotorParams::c_v},
                                         {"m2", &SegwayParams::m2, nullptr},
                                         {"l", &SegwayParams::l, nullptr}};
  for (int c = 0; c < 1 << box.size(); ++c) models_.emplace_back(box_corner(model.params(), box, uncertainty, c));
}

bool RecoveryEnvelope::recovers(const Vector6& x) const noexcept {
  return std::ranges::any_of(models_,
                             [&](const SegwayModel& m) { return recovers_under_full_voltage(m, region_, x, test_); });
}

}  // namespace segway
