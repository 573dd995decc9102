#pragma once
/// @file
/// The digital loop run offline through the board's sensors and driver: at each period the
/// true state goes through BoardModel::sense → SensorBridge::update → the law →
/// voltage_to_board → BoardModel::actuate, and the simulator holds that voltage for one period
/// (zero-order hold). For tabulating how the basin shrinks with encoder resolution, IMU noise
/// and bias, and PWM steps.

#include <cstdint>

#include "studies/basin.h"
#include "hardware/board_model.h"
#include "hardware/sensor_bridge.h"

namespace segway::hw {

struct SensedLoopOptions {
  std::uint32_t period_us = 1000;
  double horizon = 20.0;                   ///< [s]
  double fall_angle = kFallAngle;  ///< |φ1| or |φ2| of the true state beyond this is a fall [rad]
  BridgeConfig bridge;
};

struct SensedLoopResult {
  BasinResult result = BasinResult::kTimeout;
  double time = 0;           ///< when the run ended [s]
  double max_abs_phi1 = 0;   ///< of the true state [rad]
  double max_abs_phi2 = 0;
  double max_abs_u = 0;      ///< the applied voltage's largest magnitude [V]
};

/// Runs the sensed loop from x0 until the *true* state enters the certified success set (the
/// same criterion as compute_basin's: make_success_set(model, law)), falls, or the horizon
/// passes. Caveat: the set is certified for the law seeing the true state; with noise or bias
/// it is a "caught" criterion, not a proof of convergence. The board model's noise stream
/// continues from its current position (seed it per run for reproducible tables).
/// Allocation-free per period.
SensedLoopResult run_sensed_loop(Simulator& sim, const ControlLaw& law, const SuccessSet& success, BoardModel& board,
                                 const Vector6& x0, const SensedLoopOptions& options = {});

}  // namespace segway::hw
