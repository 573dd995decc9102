#include "drive_input.h"

#include <cmath>

namespace segway::controller {

DriveInput::DriveInput(const SegwayParams& p, const DriveSpec& spec, double speed_limit)
    : R_(p.R), window_(spec.position_window), timeout_ns_(spec.setpoint_timeout_ms * 1000000LL),
      ref_(p, speed_limit, spec.max_accel, spec.max_jerk) {
  check_drive_spec(spec);
}

bool DriveInput::offer(const msg::DriveSetpoint& s, std::int64_t received_ns) noexcept {
  Latest l;
  l.received_ns = received_ns;
  if (s.mode() == msg::DRIVE_SPEED && std::isfinite(s.speed())) {
    l.target = {DriveMode::kSpeed, s.speed()};
  } else if (s.mode() == msg::DRIVE_POSITION && std::isfinite(s.position())) {
    l.target = {DriveMode::kPosition, s.position()};
  } else {
    rejected_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  latest_.store(l);
  setpoints_.fetch_add(1, std::memory_order_relaxed);
  return true;
}

DriveStep DriveInput::step(const Vector6& x, double dt, bool new_run, std::int64_t now_ns) noexcept {
  std::uint64_t version = 0;
  Latest l;
  if (latest_.try_load(l, version) && version > 0) seen_ = l;
  const bool live = seen_.received_ns > 0 && now_ns - seen_.received_ns <= timeout_ns_;
  if (was_live_ && !live) {
    // Lost while it asked for motion: a controlled stop. Lost once it had brought the segway to
    // rest where it asked (the drive ended): an end.
    const bool at_rest = std::abs(ref_.speed()) <= 1e-3 && (seen_.target.mode == DriveMode::kSpeed
                                                                ? std::abs(seen_.target.value) <= 1e-3
                                                                : std::abs(seen_.target.value - ref_.position()) <= 0.01);
    (at_rest ? ends_ : losses_).fetch_add(1, std::memory_order_relaxed);
  }
  was_live_ = live;
  live_.store(live, std::memory_order_relaxed);
  if (new_run) {
    if (live) ref_.reset(-R_ * x[kPhi0], -R_ * x[kOmega0]);  // take over a moving segway where it is
    else ref_.reset(0.0, 0.0);                             // the law at rest
  } else {
    const DriveTarget target = live ? seen_.target : DriveTarget{DriveMode::kSpeed, 0.0};
    const bool clipped = ref_.advance(dt, target);
    // The position window only while driving at a speed (or stopping): at rest the reference
    // holds (the law at rest), and toward a position the reference's own position is the goal.
    const bool to_position = live && seen_.target.mode == DriveMode::kPosition;
    if (!to_position && (live || ref_.speed() != 0)) ref_.drag_within(-R_ * x[kPhi0], window_);
    if (clipped) {
      clipped_periods_.fetch_add(1, std::memory_order_relaxed);
      if (!was_clipped_) clips_.fetch_add(1, std::memory_order_relaxed);
    }
    was_clipped_ = clipped;
  }
  const double v = ref_.speed();
  speed_.store(v, std::memory_order_relaxed);
  position_.store(ref_.position(), std::memory_order_relaxed);
  if (std::abs(v) > max_speed_.load(std::memory_order_relaxed)) max_speed_.store(std::abs(v), std::memory_order_relaxed);
  return {ref_.state(), ref_.bias_voltage()};
}

}  // namespace segway::controller
