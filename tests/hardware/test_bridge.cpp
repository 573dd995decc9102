// The host's sensor bridge and the board model.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "hardware/board_model.h"
#include "hardware/sensor_bridge.h"

namespace segway::hw {
namespace {

constexpr double kTwoPi = 2 * std::numbers::pi;

BoardInfo board(std::uint32_t wcpr = 8192, std::uint32_t jcpr = 16384) {
  return {.wheel_counts_per_rev = wcpr, .joint_counts_per_rev = jcpr};
}

TEST(HwBridge, AnglesFromCountsAreExact) {
  SensorBridge br(board(8192, 16384));
  const Vector6 x = br.update(
      {.board_time_us = 1000, .wheel_counts = -40961, .joint_counts = 8191, .imu_angle_urad = 123456, .imu_rate_urad_s = -654321});
  EXPECT_DOUBLE_EQ(x[kPhi1], 0.123456);
  EXPECT_DOUBLE_EQ(x[kOmega1], -0.654321);
  EXPECT_DOUBLE_EQ(x[kPhi0], 0.123456 + kTwoPi * -40961 / 8192.0);
  EXPECT_DOUBLE_EQ(x[kPhi2], 0.123456 + kTwoPi * 8191 / 16384.0);
  // First frame: no rate kick, the relative rates are zero.
  EXPECT_EQ(x[kOmega0], x[kOmega1]);
  EXPECT_EQ(x[kOmega2], x[kOmega1]);
  EXPECT_EQ(br.resyncs(), 1u);
}

// A constant relative rate seen through floor-quantised counts at 1 kHz.
struct RampRun {
  std::vector<double> estimate, raw;
};
RampRun ramp(SensorBridge& br, double rate, std::uint32_t cpr, int frames, std::uint32_t t0_us = 0) {
  RampRun r;
  std::int32_t last = 0;
  for (int k = 0; k < frames; ++k) {
    const double t = k * 1e-3;
    const auto counts = static_cast<std::int32_t>(std::floor(rate * t / kTwoPi * cpr + 0.3));
    const SensorFrame f{.board_time_us = t0_us + static_cast<std::uint32_t>(k) * 1000u,  // wraps when t0 is near 2^32
                        .wheel_counts = counts, .joint_counts = counts};
    const Vector6 x = br.update(f);
    r.estimate.push_back(x[kOmega0]);
    r.raw.push_back(k == 0 ? 0.0 : (f.wheel_counts - last) * kTwoPi / cpr / 1e-3);
    last = f.wheel_counts;
  }
  return r;
}

double rms_error(const std::vector<double>& v, double truth, std::size_t from) {
  double s = 0;
  for (std::size_t i = from; i < v.size(); ++i) s += (v[i] - truth) * (v[i] - truth);
  return std::sqrt(s / double(v.size() - from));
}

TEST(HwBridge, RateConvergesOnARampAndFiltersQuantisation) {
  const double rate = 3.7;  // rad/s, not commensurate with the count step
  SensorBridge br(board(8192, 8192), BridgeConfig{.rate_bandwidth_hz = 50, .resync_gap_s = 0.05});
  const RampRun r = ramp(br, rate, 8192, 2000);
  // τ = 1/(2π·50) ≈ 3.2 ms: after ~10 τ (32 ms) the transient is gone.
  for (std::size_t k = 40; k < r.estimate.size(); ++k) ASSERT_NEAR(r.estimate[k], rate, 0.1 * rate) << k;
  const double est = rms_error(r.estimate, rate, 100);
  const double raw = rms_error(r.raw, rate, 100);
  EXPECT_LT(est, 0.15 * raw) << "estimate rms " << est << " raw differencing rms " << raw;
  // And the mean is right (type-2 loop: no lag on a constant rate).
  double mean = 0;
  for (std::size_t k = 100; k < r.estimate.size(); ++k) mean += r.estimate[k];
  mean /= double(r.estimate.size() - 100);
  EXPECT_NEAR(mean, rate, 0.01);
}

TEST(HwBridge, UnwrapsCountsAndTimeAcrossU32Wrap) {
  const double rate = 2.0;
  SensorBridge br(board(8192, 8192));
  const RampRun r = ramp(br, rate, 8192, 500, 0xFFFFFFFFu - 200'000u);  // board time wraps at frame 200
  EXPECT_EQ(br.resyncs(), 1u);  // the wrap is not a gap
  for (std::size_t k = 100; k < r.estimate.size(); ++k) ASSERT_NEAR(r.estimate[k], rate, 0.2) << k;

  // Counts wrapping the i32 range: still a small step, no rate spike.
  SensorBridge b2(board(8192, 8192));
  SensorFrame f{.board_time_us = 0, .wheel_counts = 2147483600};
  b2.update(f);
  for (int k = 1; k <= 100; ++k) {
    f.board_time_us = static_cast<std::uint32_t>(k) * 1000u;
    f.wheel_counts = static_cast<std::int32_t>(static_cast<std::uint32_t>(2147483600) + static_cast<std::uint32_t>(k));
    const Vector6 x = b2.update(f);
    ASSERT_LT(std::abs(x[kOmega0]), 1.0) << k;  // true rate 2π/8192 per ms ≈ 0.77 rad/s
  }
}

TEST(HwBridge, ResyncsOnAGapAndOnTimeGoingBack) {
  SensorBridge br(board(8192, 8192), BridgeConfig{.rate_bandwidth_hz = 50, .resync_gap_s = 0.05});
  ramp(br, 5.0, 8192, 200);  // t up to 0.199 s, rate estimate ≈ 5
  EXPECT_EQ(br.resyncs(), 1u);
  SensorFrame f{.board_time_us = 199'000 + 60'000, .wheel_counts = 100000};  // 60 ms gap, and the counts jumped by a lot
  Vector6 x = br.update(f);
  EXPECT_EQ(br.resyncs(), 2u);
  EXPECT_EQ(x[kOmega0], 0.0);  // no kick from the jump
  EXPECT_DOUBLE_EQ(x[kPhi0], kTwoPi * 100000 / 8192.0);
  f.board_time_us += 1000;
  x = br.update(f);
  EXPECT_EQ(br.resyncs(), 2u);
  EXPECT_EQ(x[kOmega0], 0.0);  // standing still after the resync
  f.board_time_us -= 5000;  // backwards
  f.wheel_counts = 0;
  x = br.update(f);
  EXPECT_EQ(br.resyncs(), 3u);
  EXPECT_EQ(x[kOmega0], 0.0);
  // A gap just within the limit is not a resync.
  f.board_time_us += 50'000;
  br.update(f);
  EXPECT_EQ(br.resyncs(), 3u);
  br.reset();
  br.update(f);
  EXPECT_EQ(br.resyncs(), 4u);
}

TEST(HwBridge, RefusesBadConfiguration) {
  EXPECT_THROW(SensorBridge(board(0, 1)), std::invalid_argument);
  EXPECT_THROW(SensorBridge(board(1, 0)), std::invalid_argument);
  EXPECT_THROW(SensorBridge(board(), BridgeConfig{.rate_bandwidth_hz = 0}), std::invalid_argument);
  EXPECT_THROW(SensorBridge(board(), BridgeConfig{.rate_bandwidth_hz = NAN}), std::invalid_argument);
  EXPECT_THROW(SensorBridge(board(), BridgeConfig{.resync_gap_s = -1}), std::invalid_argument);
}

TEST(HwBridge, VoltageToBoardClampsAndRounds) {
  using B = SensorBridge;
  EXPECT_EQ(B::voltage_to_board(1.2344, 24, 24000), 1234);
  EXPECT_EQ(B::voltage_to_board(1.2346, 24, 24000), 1235);
  EXPECT_EQ(B::voltage_to_board(-1.2346, 24, 24000), -1235);
  EXPECT_EQ(B::voltage_to_board(30, 24, 24000), 24000);
  EXPECT_EQ(B::voltage_to_board(-30, 24, 24000), -24000);
  EXPECT_EQ(B::voltage_to_board(30, 24, 12000), 12000);   // the driver's limit is lower
  EXPECT_EQ(B::voltage_to_board(-30, 10, 24000), -10000); // u0 is lower
  EXPECT_EQ(B::voltage_to_board(5.0, 4.9996, 24000), 4999);  // never rounded past the limit
  EXPECT_EQ(B::voltage_to_board(100, 100, 65535), 32767); // the i16 range
  EXPECT_EQ(B::voltage_to_board(NAN, 24, 24000), 0);
  EXPECT_EQ(B::voltage_to_board(INFINITY, 24, 24000), 0);
  EXPECT_EQ(B::voltage_to_board(-INFINITY, 24, 24000), 0);
  EXPECT_EQ(B::voltage_to_board(1, NAN, 24000), 0);
  EXPECT_EQ(B::voltage_to_board(1, -1, 24000), 0);
}

TEST(HwBoardModel, QuantisesByFloorAndRoundTripsThroughTheBridge) {
  BoardModel m({.wheel_counts_per_rev = 1000, .joint_counts_per_rev = 2000}, 1);
  const Vector6 x = (Vector6() << 1.0, 0.1, -0.2, 3.0, 0.5, -1.0).finished();
  const SensorFrame f = m.sense(x, 777);
  EXPECT_EQ(f.wheel_counts, static_cast<std::int32_t>(std::floor(0.9 / kTwoPi * 1000)));
  EXPECT_EQ(f.joint_counts, static_cast<std::int32_t>(std::floor(-0.3 / kTwoPi * 2000)));  // floor, not trunc
  EXPECT_LT(f.joint_counts, 0);
  EXPECT_EQ(f.imu_angle_urad, 100000);
  EXPECT_EQ(f.imu_rate_urad_s, 500000);
  EXPECT_EQ(f.board_time_us, 777u);
  EXPECT_EQ(f.imu_time_us, 777u);
  EXPECT_EQ(f.supply_mv, 24000);
  EXPECT_EQ(f.status, 0);

  SensorBridge br(board(1000, 2000));
  const Vector6 y = br.update(f);
  EXPECT_NEAR(y[kPhi0], x[kPhi0], kTwoPi / 1000);
  EXPECT_LE(y[kPhi0], x[kPhi0]);
  EXPECT_NEAR(y[kPhi2], x[kPhi2], kTwoPi / 2000);
  EXPECT_NEAR(y[kPhi1], x[kPhi1], 1e-6);
}

TEST(HwBoardModel, NoiseAndBiasHaveTheirStatisticsAndAreDeterministicPerSeed) {
  const BoardImperfections imp{.imu_angle_noise_rad = 0.01, .imu_rate_noise_rad_s = 0.1, .imu_angle_bias_rad = 0.02,
                               .imu_rate_bias_rad_s = -0.05};
  BoardModel a(imp, 42), b(imp, 42), c(imp, 43);
  const Vector6 x = Vector6::Zero();
  const int n = 20000;
  double sa = 0, sa2 = 0, sr = 0, sr2 = 0;
  bool differs = false;
  for (int k = 0; k < n; ++k) {
    const SensorFrame fa = a.sense(x, 0), fb = b.sense(x, 0), fc = c.sense(x, 0);
    ASSERT_EQ(fa, fb);
    differs |= !(fa == fc);
    const double ang = fa.imu_angle_urad * 1e-6, rate = fa.imu_rate_urad_s * 1e-6;
    sa += ang;
    sa2 += ang * ang;
    sr += rate;
    sr2 += rate * rate;
  }
  EXPECT_TRUE(differs);
  const double ma = sa / n, mr = sr / n;
  EXPECT_NEAR(ma, 0.02, 3 * 0.01 / std::sqrt(n) * 2);
  EXPECT_NEAR(std::sqrt(sa2 / n - ma * ma), 0.01, 0.0005);
  EXPECT_NEAR(mr, -0.05, 3 * 0.1 / std::sqrt(n) * 2);
  EXPECT_NEAR(std::sqrt(sr2 / n - mr * mr), 0.1, 0.005);
}

TEST(HwBoardModel, ActuateClampsQuantisesAndObeysEnable) {
  BoardModel ideal({}, 0);
  EXPECT_DOUBLE_EQ(ideal.actuate(12345, true), 12.345);
  EXPECT_DOUBLE_EQ(ideal.actuate(30000, true), 24.0);
  EXPECT_DOUBLE_EQ(ideal.actuate(-30000, true), -24.0);
  EXPECT_EQ(ideal.sense(Vector6::Zero(), 0).applied_mv, -24000);
  EXPECT_EQ(ideal.sense(Vector6::Zero(), 0).status, kStatusMotorEnabled);
  EXPECT_DOUBLE_EQ(ideal.actuate(12345, false), 0.0);
  EXPECT_EQ(ideal.sense(Vector6::Zero(), 0).status, 0);

  BoardModel pwm({.pwm_steps = 100, .supply_v = 24}, 0);  // 0.24 V steps
  EXPECT_NEAR(pwm.actuate(1000, true), 0.96, 1e-12);     // 4.17 steps → 4
  EXPECT_NEAR(pwm.actuate(1100, true), 1.2, 1e-12);      // 4.58 steps → 5
  EXPECT_NEAR(pwm.actuate(-1100, true), -1.2, 1e-12);
  EXPECT_NEAR(pwm.actuate(32000, true), 24.0, 1e-12);
}

TEST(HwBoardModel, RefusesImpossibleBoards) {
  EXPECT_THROW(BoardModel({.wheel_counts_per_rev = 0}, 0), std::invalid_argument);
  EXPECT_THROW(BoardModel({.joint_counts_per_rev = 0}, 0), std::invalid_argument);
  EXPECT_THROW(BoardModel({.imu_angle_noise_rad = -1}, 0), std::invalid_argument);
  EXPECT_THROW(BoardModel({.imu_rate_noise_rad_s = NAN}, 0), std::invalid_argument);
  EXPECT_THROW(BoardModel({.supply_v = 0}, 0), std::invalid_argument);
  EXPECT_THROW(BoardModel({.supply_v = 100}, 0), std::invalid_argument);
}

}  // namespace
}  // namespace segway::hw
