#pragma once
/// @file
/// The motor board's side, as a model: the plant state seen through its sensors (encoder
/// quantisation, IMU noise and bias) and a voltage through its driver (PWM quantisation,
/// supply limit). Pure and deterministic per seed; sense() and actuate() allocate nothing.

#include <cstdint>
#include <random>

#include "hardware/protocol.h"
#include "hardware/sensor_bridge.h"
#include "model/segway_model.h"

namespace segway::hw {

struct BoardImperfections {
  std::uint32_t wheel_counts_per_rev = 8192;   ///< motor encoder, per wheel revolution
  std::uint32_t joint_counts_per_rev = 16384;  ///< inter-link joint encoder
  double imu_angle_noise_rad = 0;   ///< standard deviation of white noise on φ1
  double imu_rate_noise_rad_s = 0;  ///< standard deviation of white noise on ω1
  double imu_angle_bias_rad = 0;
  double imu_rate_bias_rad_s = 0;
  std::uint32_t pwm_steps = 0;  ///< 0: ideal driver; else the voltage is quantised to supply/pwm_steps
  double supply_v = 24;         ///< the driver's limit [V]
};

/// Refuses what a board cannot have, naming the field: a zero counts per revolution,
/// negative or non-finite noise, non-finite bias, a supply not in (0, 65.535] V.
/// @throws std::invalid_argument
void validate(const BoardImperfections& b);

class BoardModel {
 public:
  /// @throws std::invalid_argument (see validate()).
  BoardModel(const BoardImperfections& imperfections, std::uint64_t seed);

  /// The SENSOR frame of state x at board time t: encoder counts = floor of the relative angle
  /// in counts (saturated to i32), IMU angle and rate with bias and Gaussian noise rounded to
  /// µrad (µrad/s), imu_time_us = t, supply and applied voltage, status bit MOTOR_ENABLED from
  /// the last actuate(). The caller adds the other status bits.
  SensorFrame sense(const Vector6& x, std::uint32_t board_time_us);

  /// The voltage the driver puts out for a demand [V]: 0 when not enabled, else clamped to
  /// ±supply and, with pwm_steps, rounded to the nearest multiple of supply/pwm_steps.
  double actuate(std::int16_t voltage_mv, bool enable);

  /// What this board's HELLO_ACK tells the host's SensorBridge, at the loop's period.
  BoardInfo info(std::uint32_t period_us) const {
    return {kProtocolVersion, period_us, imp_.wheel_counts_per_rev, imp_.joint_counts_per_rev, supply_mv_};
  }
  std::uint16_t supply_mv() const { return supply_mv_; }

 private:
  BoardImperfections imp_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::uint16_t supply_mv_;
  double applied_v_ = 0;
  bool enabled_ = false;
};

}  // namespace segway::hw
