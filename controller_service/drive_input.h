#pragma once
/// @file
/// The controller's side of driving (control/drive.h): the newest setpoint handed from the
/// setpoint listener to the control path, its age, the reference motion, and what was clipped
/// or lost. Lock-free and allocation-free on both sides.

#include <atomic>
#include <cstdint>

#include "control/drive.h"
#include "rt/seqlock.h"
#include "segway.h"

namespace segway::controller {

/// What the reference does at a state, for the command and the counters.
struct DriveStep {
  Vector6 reference;  ///< x_r
  double bias = 0;    ///< u* of the reference speed [V]
};

class DriveInput {
 public:
  /// @param speed_limit  drive_speed_limit() of the controller's model [m/s]
  DriveInput(const SegwayParams& p, const DriveSpec& spec, double speed_limit);

  /// Setpoint listener: a setpoint as received. False (and counted, nothing applied) when it is
  /// not one: a mode other than DRIVE_SPEED / DRIVE_POSITION, or a non-finite value.
  bool offer(const msg::DriveSetpoint& s, std::int64_t received_ns) noexcept;

  /// Control path, once per state: x the measured state, dt the plant time since the previous
  /// state of the same run (new_run: the first of a run, dt ignored). On a new run the
  /// reference starts at rest at the origin (the law at rest) unless a live setpoint is driving,
  /// then where the segway is, at its speed.
  DriveStep step(const Vector6& x, double dt, bool new_run, std::int64_t now_ns) noexcept;

  const MotionReference& reference() const noexcept { return ref_; }
  double speed_limit() const noexcept { return ref_.speed_limit(); }

  /// Counters (any thread).
  std::uint64_t setpoints() const noexcept { return setpoints_.load(std::memory_order_relaxed); }
  std::uint64_t rejected() const noexcept { return rejected_.load(std::memory_order_relaxed); }
  std::uint64_t clipped_periods() const noexcept { return clipped_periods_.load(std::memory_order_relaxed); }
  std::uint64_t clips() const noexcept { return clips_.load(std::memory_order_relaxed); }
  /// Setpoint streams lost while they asked for motion (each a controlled stop).
  std::uint64_t losses() const noexcept { return losses_.load(std::memory_order_relaxed); }
  /// ... and those that ended with the segway at rest where they asked (a drive that finished).
  std::uint64_t ends() const noexcept { return ends_.load(std::memory_order_relaxed); }
  double max_reference_speed() const noexcept { return max_speed_.load(std::memory_order_relaxed); }
  double reference_speed() const noexcept { return speed_.load(std::memory_order_relaxed); }
  double reference_position() const noexcept { return position_.load(std::memory_order_relaxed); }
  bool driving() const noexcept { return live_.load(std::memory_order_relaxed); }

 private:
  struct Latest {
    DriveTarget target;
    std::int64_t received_ns = 0;
  };
  double R_, window_;
  std::int64_t timeout_ns_;
  MotionReference ref_;
  rt::SeqLock<Latest> latest_;
  Latest seen_{};        // control path: the last setpoint it loaded
  bool was_live_ = false, was_clipped_ = false;
  std::atomic<std::uint64_t> setpoints_{0}, rejected_{0}, clipped_periods_{0}, clips_{0}, losses_{0}, ends_{0};
  std::atomic<double> max_speed_{0}, speed_{0}, position_{0};
  std::atomic<bool> live_{false};
};

}  // namespace segway::controller
