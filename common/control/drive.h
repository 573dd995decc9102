#pragma once
/// @file
/// Driving at a commanded speed: the reference motion the law tracks, and the law about it.
///
/// A steady motion at speed v has the voltage u* (model/steady_motion.h) and its deviation obeys
/// the model at rest with ũ = u − u*. So any law designed at rest tracks it as
///   u = sat_u0( u*(v_r) + law(x − x_r) ),  x_r = (−p_r/R, 0, 0, −v_r/R, 0, 0),
/// with `law` unsaturated (its inner saturations kept): the unstable mode gets all the authority
/// the bias leaves on each side. The wheel's mode, placed at rest on φ0, then tracks the
/// reference position p_r(t) and speed v_r(t): a speed loop whose position memory brings the
/// segway to where the profile puts it. At v_r = 0, p_r = 0 this is the law at rest, bit for bit.
///
/// The reference moves toward the setpoint within an envelope: |v_r| ≤ the speed limit (a share
/// of the speed at which the narrow side of the region is still the configured angle),
/// |v_r'| ≤ max_accel and |v_r''| ≤ max_jerk. A setpoint beyond the limit is clipped and
/// counted; a lost one (older than the timeout) sets the target to 0: a controlled stop at
/// max_accel, never a jump. While it drives at a speed (a live speed setpoint, or the reference
/// still moving) the reference position is kept within position_window of the measured one;
/// toward a position it is not, since there the reference's position is the goal. The loop
/// lags a ramp (to lean forward the wheel must first roll back), and a full position memory
/// would make it overshoot the speed to catch up; with the window it is a speed loop whose
/// small position memory still stops it where the profile says.

#include <cstdint>

#include "analysis/controllability.h"
#include "control/control_law.h"
#include "control/controller_spec.h"
#include "model/steady_motion.h"

namespace segway {

/// The speed envelope of spec for this region at rest [m/s]: spec.envelope_fraction × the
/// speed at which the narrow side's limit angle is spec.min_limit_angle_deg.
/// 0 (it may stand, not drive) when the region at rest is narrower than that angle.
/// @throws std::invalid_argument on a spec out of range.
double drive_speed_limit(const ControllabilityRegion& region, const SegwayParams& p, const DriveSpec& spec);

/// @throws std::invalid_argument naming the controller.drive key out of range.
void check_drive_spec(const DriveSpec& spec);

enum class DriveMode : std::uint8_t { kSpeed = 0, kPosition = 1 };

/// What the reference moves toward in one period.
struct DriveTarget {
  DriveMode mode = DriveMode::kSpeed;
  double value = 0;  ///< speed [m/s] or position of the wheel centre [m]
};

/// The reference motion: position, speed and acceleration of the wheel centre (an S-curve:
/// acceleration and jerk bounded), advanced once per state. Allocation-free and noexcept after
/// construction (it runs on the control path).
class MotionReference {
 public:
  /// @throws std::invalid_argument on a speed limit < 0 (0: it stands), max_accel or max_jerk not > 0.
  MotionReference(const SegwayParams& p, double speed_limit, double max_accel, double max_jerk);

  /// Puts the reference at position [m] moving at speed [m/s] (clamped to the limit), not accelerating.
  void reset(double position, double speed) noexcept;
  /// Moves the reference dt [s] toward target. Returns true when the target asked for more
  /// than the envelope allows (a speed, or the cruise toward a position, beyond the limit).
  bool advance(double dt, const DriveTarget& target) noexcept;

  /// Keeps the reference position within `window` of the measured position [m].
  void drag_within(double measured, double window) noexcept {
    if (position_ > measured + window) position_ = measured + window;
    else if (position_ < measured - window) position_ = measured - window;
  }
  double position() const noexcept { return position_; }
  double speed() const noexcept { return speed_; }
  double acceleration() const noexcept { return accel_now_; }
  double speed_limit() const noexcept { return limit_; }
  double max_accel() const noexcept { return accel_; }
  /// The reference state x_r = (−p_r/R, 0, 0, −v_r/R, 0, 0).
  Vector6 state() const noexcept;
  /// u* of the reference speed [V].
  double bias_voltage() const noexcept { return bias_per_speed_ * speed_; }

 private:
  double R_, bias_per_speed_, limit_, accel_, jerk_;
  double position_ = 0, speed_ = 0, accel_now_ = 0;
};

/// u = u* + law(x − x_r), saturated to |u| ≤ u0 when `saturate` (law given unsaturated).
inline double track(const ControlLaw& law, const Vector6& x, const Vector6& x_r, double bias, double u0,
                    bool saturate) noexcept {
  const double u = bias + law.voltage(x - x_r);
  return saturate ? segway::saturate(u, u0) : u;
}

/// The tracking law seen from a steady motion, for the analysis: on deviations x̃ = x − x*,
/// ũ = sat_u0(u* + law(x̃)) − u*, which the model at rest integrates exactly as the segway at
/// that speed (model/steady_motion.h). At speed 0 it is sat_u0(law(x̃)).
class SteadyMotionLaw final : public ControlLaw {
 public:
  /// `unsaturated`: the law built with saturate = false; it must outlive this.
  SteadyMotionLaw(const ControlLaw& unsaturated, const SteadyMotion& motion, double u0)
      : law_(unsaturated), bias_(motion.bias_voltage), u0_(u0) {}
  double voltage(const Vector6& x) const noexcept override {
    return segway::saturate(bias_ + law_.voltage(x), u0_) - bias_;
  }

 private:
  const ControlLaw& law_;
  double bias_, u0_;
};

}  // namespace segway
