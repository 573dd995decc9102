#include "hardware/board_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace segway::hw {
namespace {

std::int32_t saturate_i32(double v) {
  constexpr double lo = std::numeric_limits<std::int32_t>::min();
  constexpr double hi = std::numeric_limits<std::int32_t>::max();
  if (!(v >= lo)) return std::numeric_limits<std::int32_t>::min();  // NaN too
  if (v > hi) return std::numeric_limits<std::int32_t>::max();
  return static_cast<std::int32_t>(v);
}

void require(bool ok, const char* field, const std::string& rule, double value) {
  if (!ok) throw std::invalid_argument(std::string(field) + ": " + rule + " (got " + std::to_string(value) + ")");
}

}  // namespace

void validate(const BoardImperfections& b) {
  require(b.wheel_counts_per_rev > 0, "wheel_counts_per_rev", "must be > 0", b.wheel_counts_per_rev);
  require(b.joint_counts_per_rev > 0, "joint_counts_per_rev", "must be > 0", b.joint_counts_per_rev);
  require(std::isfinite(b.imu_angle_noise_rad) && b.imu_angle_noise_rad >= 0, "imu_angle_noise_rad",
          "must be finite and >= 0", b.imu_angle_noise_rad);
  require(std::isfinite(b.imu_rate_noise_rad_s) && b.imu_rate_noise_rad_s >= 0, "imu_rate_noise_rad_s",
          "must be finite and >= 0", b.imu_rate_noise_rad_s);
  require(std::isfinite(b.imu_angle_bias_rad), "imu_angle_bias_rad", "must be finite", b.imu_angle_bias_rad);
  require(std::isfinite(b.imu_rate_bias_rad_s), "imu_rate_bias_rad_s", "must be finite", b.imu_rate_bias_rad_s);
  require(std::isfinite(b.supply_v) && b.supply_v > 0 && b.supply_v <= 65.535, "supply_v", "must be in (0, 65.535]",
          b.supply_v);
}

BoardModel::BoardModel(const BoardImperfections& imperfections, std::uint64_t seed)
    : imp_(imperfections), rng_(seed), supply_mv_(0) {
  validate(imp_);
  supply_mv_ = static_cast<std::uint16_t>(std::lround(imp_.supply_v * 1000.0));
}

SensorFrame BoardModel::sense(const Vector6& x, std::uint32_t board_time_us) {
  constexpr double two_pi = 2 * std::numbers::pi;
  SensorFrame f;
  f.board_time_us = board_time_us;
  f.imu_time_us = board_time_us;
  f.wheel_counts = saturate_i32(std::floor((x[kPhi0] - x[kPhi1]) / two_pi * imp_.wheel_counts_per_rev));
  f.joint_counts = saturate_i32(std::floor((x[kPhi2] - x[kPhi1]) / two_pi * imp_.joint_counts_per_rev));
  double angle = x[kPhi1] + imp_.imu_angle_bias_rad;
  if (imp_.imu_angle_noise_rad > 0) angle += imp_.imu_angle_noise_rad * normal_(rng_);
  double rate = x[kOmega1] + imp_.imu_rate_bias_rad_s;
  if (imp_.imu_rate_noise_rad_s > 0) rate += imp_.imu_rate_noise_rad_s * normal_(rng_);
  f.imu_angle_urad = saturate_i32(std::round(angle * 1e6));
  f.imu_rate_urad_s = saturate_i32(std::round(rate * 1e6));
  f.supply_mv = supply_mv_;
  f.applied_mv = static_cast<std::int16_t>(std::lround(applied_v_ * 1000.0));
  f.status = enabled_ ? kStatusMotorEnabled : 0;
  return f;
}

double BoardModel::actuate(std::int16_t voltage_mv, bool enable) {
  enabled_ = enable;
  if (!enable) {
    applied_v_ = 0;
    return applied_v_;
  }
  const double supply = supply_mv_ * 1e-3;
  double v = std::clamp(voltage_mv * 1e-3, -supply, supply);
  if (imp_.pwm_steps > 0) {
    const double step = supply / imp_.pwm_steps;
    v = std::round(v / step) * step;
  }
  applied_v_ = v;
  return applied_v_;
}

}  // namespace segway::hw
