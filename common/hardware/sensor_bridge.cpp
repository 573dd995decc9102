#include "hardware/sensor_bridge.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace segway::hw {

void RateTracker::update(double theta, double dt) {
  if (dt != last_dt_) {
    const double p = std::exp(-omega_n_ * dt);
    alpha_ = 1.0 - p * p;
    beta_ = (1.0 - p) * (1.0 - p);
    last_dt_ = dt;
  }
  theta_ += rate_ * dt;
  const double e = theta - theta_;
  theta_ += alpha_ * e;
  rate_ += beta_ * e / dt;
}

SensorBridge::SensorBridge(const BoardInfo& board, const BridgeConfig& config)
    : board_(board),
      config_(config),
      wheel_rad_per_count_(2 * std::numbers::pi / double(board.wheel_counts_per_rev)),
      joint_rad_per_count_(2 * std::numbers::pi / double(board.joint_counts_per_rev)),
      wheel_(2 * std::numbers::pi * config.rate_bandwidth_hz),
      joint_(2 * std::numbers::pi * config.rate_bandwidth_hz) {
  if (board.wheel_counts_per_rev == 0) throw std::invalid_argument("wheel_counts_per_rev: must be > 0");
  if (board.joint_counts_per_rev == 0) throw std::invalid_argument("joint_counts_per_rev: must be > 0");
  if (!(std::isfinite(config.rate_bandwidth_hz) && config.rate_bandwidth_hz > 0))
    throw std::invalid_argument("rate_bandwidth_hz: must be finite and > 0 (got " +
                                std::to_string(config.rate_bandwidth_hz) + ")");
  if (!(std::isfinite(config.resync_gap_s) && config.resync_gap_s > 0))
    throw std::invalid_argument("resync_gap_s: must be finite and > 0 (got " + std::to_string(config.resync_gap_s) +
                                ")");
}

Vector6 SensorBridge::update(const SensorFrame& f) {
  const double phi1 = f.imu_angle_urad * 1e-6;
  const double omega1 = f.imu_rate_urad_s * 1e-6;
  const double rel0 = f.wheel_counts * wheel_rad_per_count_;
  const double rel2 = f.joint_counts * joint_rad_per_count_;

  bool resync = !have_last_;
  double dt = 0;
  if (have_last_) {
    const std::int32_t d_us = static_cast<std::int32_t>(f.board_time_us - last_time_us_);  // u32 wrap-safe
    dt = d_us * 1e-6;
    if (d_us < 0 || dt > config_.resync_gap_s) resync = true;
  }
  if (resync) {
    wheel_total_ = 0;
    joint_total_ = 0;
    wheel_.reset(0);
    joint_.reset(0);
    ++resyncs_;
  } else {
    // The trackers run on counts unwrapped since the resync (i32 differences: wrap-safe).
    wheel_total_ += static_cast<std::int32_t>(static_cast<std::uint32_t>(f.wheel_counts) -
                                              static_cast<std::uint32_t>(last_wheel_counts_));
    joint_total_ += static_cast<std::int32_t>(static_cast<std::uint32_t>(f.joint_counts) -
                                              static_cast<std::uint32_t>(last_joint_counts_));
    if (dt > 0) {
      wheel_.update(double(wheel_total_) * wheel_rad_per_count_, dt);
      joint_.update(double(joint_total_) * joint_rad_per_count_, dt);
    }
  }
  have_last_ = true;
  last_time_us_ = f.board_time_us;
  last_wheel_counts_ = f.wheel_counts;
  last_joint_counts_ = f.joint_counts;

  Vector6 x;
  x << phi1 + rel0, phi1, phi1 + rel2, omega1 + wheel_.rate(), omega1, omega1 + joint_.rate();
  return x;
}

std::int16_t SensorBridge::voltage_to_board(double u, double u0, std::uint16_t max_mv) {
  if (!std::isfinite(u) || !std::isfinite(u0) || !(u0 > 0)) return 0;
  const double limit = std::min({std::floor(u0 * 1000.0), double(max_mv), 32767.0});
  return static_cast<std::int16_t>(std::lround(std::clamp(u * 1000.0, -limit, limit)));
}

}  // namespace segway::hw
