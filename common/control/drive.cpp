#include "control/drive.h"

#include <cmath>
#include <stdexcept>

namespace segway {

namespace {
constexpr double kApproachRate = 2.0;  ///< [1/s]: the last part of a position approach
}  // namespace

void check_drive_spec(const DriveSpec& spec) {
  if (!(spec.min_limit_angle_deg > 0 && spec.min_limit_angle_deg < 90))
    throw std::invalid_argument("controller.drive.min_limit_angle_deg must be in (0, 90)");
  if (!(spec.envelope_fraction > 0 && spec.envelope_fraction <= 1))
    throw std::invalid_argument("controller.drive.envelope_fraction must be in (0, 1]");
  if (!(std::isfinite(spec.max_accel) && spec.max_accel > 0))
    throw std::invalid_argument("controller.drive.max_accel must be > 0");
  if (!(std::isfinite(spec.max_jerk) && spec.max_jerk > 0))
    throw std::invalid_argument("controller.drive.max_jerk must be > 0");
  if (!(std::isfinite(spec.position_window) && spec.position_window > 0))
    throw std::invalid_argument("controller.drive.position_window_m must be > 0");
  if (spec.setpoint_timeout_ms <= 0) throw std::invalid_argument("controller.drive.setpoint_timeout_ms must be > 0");
}

double drive_speed_limit(const ControllabilityRegion& region, const SegwayParams& p, const DriveSpec& spec) {
  check_drive_spec(spec);
  return spec.envelope_fraction * speed_for_limit_angle(region, p, spec.min_limit_angle_deg * kRadPerDeg);
}

MotionReference::MotionReference(const SegwayParams& p, double speed_limit, double max_accel, double max_jerk)
    : R_(p.R), bias_per_speed_(steady_motion(p, 1.0).bias_voltage), limit_(speed_limit), accel_(max_accel),
      jerk_(max_jerk) {
  if (!(std::isfinite(speed_limit) && speed_limit >= 0))
    throw std::invalid_argument("drive: the speed limit must be >= 0");
  if (!(std::isfinite(max_accel) && max_accel > 0)) throw std::invalid_argument("drive: max_accel must be > 0");
  if (!(std::isfinite(max_jerk) && max_jerk > 0)) throw std::invalid_argument("drive: max_jerk must be > 0");
}

void MotionReference::reset(double position, double speed) noexcept {
  position_ = std::isfinite(position) ? position : 0.0;
  speed_ = std::isfinite(speed) ? saturate(speed, limit_) : 0.0;
  accel_now_ = 0;
}

bool MotionReference::advance(double dt, const DriveTarget& target) noexcept {
  if (!(dt > 0) || !std::isfinite(dt)) return false;
  bool clipped = false;
  double v_target = 0;
  if (!std::isfinite(target.value)) {
    v_target = 0;  // refused upstream; here: stop
  } else if (target.mode == DriveMode::kSpeed) {
    clipped = std::abs(target.value) > limit_;
    v_target = saturate(target.value, limit_);
  } else {
    // Toward a position: a speed from which half of max_accel stops at it (the other half is
    // the jerk-limited acceleration's lag), and near it a first-order approach (kApproachRate)
    // that the S-curve follows without a limit cycle.
    const double d = target.value - position_;
    v_target = std::copysign(std::min({std::sqrt(accel_ * std::abs(d)), kApproachRate * std::abs(d), limit_}), d);
  }
  // The acceleration toward the speed: the fastest from which max_jerk still ends it at the
  // target speed (no overshoot), itself reached at max_jerk.
  const double e = v_target - speed_;
  const double a_target = std::copysign(std::min(std::sqrt(2.0 * jerk_ * std::abs(e)), accel_), e);
  const double a_next = accel_now_ + saturate(a_target - accel_now_, jerk_ * dt);
  const double v_next = saturate(speed_ + 0.5 * (accel_now_ + a_next) * dt, limit_);
  position_ += 0.5 * (speed_ + v_next) * dt;
  speed_ = v_next;
  accel_now_ = a_next;
  if (std::abs(v_target - speed_) <= jerk_ * dt * dt && std::abs(accel_now_) <= jerk_ * dt) {
    speed_ = v_target;  // reached (within one step's jerk): no chatter about it
    accel_now_ = 0;
  }
  if (target.mode == DriveMode::kPosition && std::isfinite(target.value) && std::abs(target.value - position_) < 1e-4 &&
      std::abs(speed_) <= kApproachRate * 1e-4 + jerk_ * dt * dt) {
    position_ = target.value;  // arrived
    speed_ = 0;
    accel_now_ = 0;
  }
  return clipped;
}

Vector6 MotionReference::state() const noexcept {
  Vector6 x = Vector6::Zero();
  x[kPhi0] = -position_ / R_;
  x[kOmega0] = -speed_ / R_;
  return x;
}

}  // namespace segway
