#pragma once
/// @file
/// The host's side of the motor board: a SENSOR frame to the model's state x, and a voltage
/// to the board's millivolts. Pure and allocation-free.

#include <cstdint>

#include "hardware/protocol.h"
#include "model/segway_model.h"

namespace segway::hw {

/// What the board said in its HELLO_ACK.
struct BoardInfo {
  std::uint16_t protocol_version = kProtocolVersion;
  std::uint32_t period_us = 1000;
  std::uint32_t wheel_counts_per_rev = 8192;
  std::uint32_t joint_counts_per_rev = 16384;
  std::uint16_t max_voltage_mv = 24000;

  static BoardInfo from(const HelloAck& ack) {
    return {ack.protocol_version, ack.period_us, ack.wheel_counts_per_rev, ack.joint_counts_per_rev,
            ack.max_voltage_mv};
  }
};

struct BridgeConfig {
  double rate_bandwidth_hz = 50;  ///< natural frequency of the encoder-rate tracking loops [Hz]
  double resync_gap_s = 0.05;     ///< a board-time gap beyond this re-initialises the loops [s]
};

/// One second-order tracking loop (a PLL-style encoder velocity estimator): estimates angle
/// θ̂ and rate ω̂ of a quantised angle. Continuous model: e = θ − θ̂, θ̂' = ω̂ + 2ζω_n e,
/// ω̂' = ω_n² e with ζ = 1 (critically damped). Discretised on each frame's own dt by pole
/// matching (an α-β tracker): predict θ̂ ← θ̂ + ω̂·dt, then with e = θ − θ̂,
/// θ̂ ← θ̂ + α e, ω̂ ← ω̂ + β e / dt, α = 1 − p², β = (1 − p)², p = exp(−ω_n dt). The error
/// dynamics then have the double pole z = p, the image of s = −ω_n: critically damped and
/// stable for every dt > 0, and type 2 (no steady-state error on a constant rate).
class RateTracker {
 public:
  explicit RateTracker(double omega_n = 0) : omega_n_(omega_n) {}
  /// Starts at angle theta with zero rate (no rate kick).
  void reset(double theta) {
    theta_ = theta;
    rate_ = 0;
  }
  /// One measurement dt seconds after the previous one (dt > 0).
  void update(double theta, double dt);
  double rate() const { return rate_; }

 private:
  double omega_n_;
  double theta_ = 0;
  double rate_ = 0;
  double last_dt_ = -1, alpha_ = 0, beta_ = 0;  // gains cached for the last dt
};

/// SENSOR frame → x = (φ0, φ1, φ2, ω0, ω1, ω2):
///   φ1 = IMU angle, ω1 = IMU rate,
///   φ0 = φ1 + 2π·wheel_counts/cpr_w, φ2 = φ1 + 2π·joint_counts/cpr_j (exact from the counts),
///   ω0 = ω1 + rate of (φ0 − φ1), ω2 = ω1 + rate of (φ2 − φ1), each rate from a RateTracker
///   on the board's time stamps. The trackers re-initialise (zero relative rate) on the first
///   frame, after a board-time gap > resync_gap_s and when the board time goes back; a frame
///   with the same board time as the last leaves them as they are. Time differences are u32
///   wrap-around safe; the relative counts are unwrapped the same way (int32 differences).
class SensorBridge {
 public:
  /// @throws std::invalid_argument on a zero counts-per-revolution or a non-positive or
  /// non-finite bandwidth or gap.
  SensorBridge(const BoardInfo& board, const BridgeConfig& config = {});

  /// Forgets the past: the next frame re-initialises the trackers.
  void reset() { have_last_ = false; }

  /// The state the frame shows. Allocation-free.
  Vector6 update(const SensorFrame& frame);

  /// Number of re-initialisations so far (the first frame included).
  std::uint64_t resyncs() const { return resyncs_; }

  /// Voltage [V] → the board's mV: clamped to |u| ≤ min(u0, max_mv/1000) (and the i16 range),
  /// rounded to the nearest mV; a non-finite u, or a non-finite or non-positive u0, gives 0.
  static std::int16_t voltage_to_board(double u, double u0, std::uint16_t max_mv);

 private:
  BoardInfo board_;
  BridgeConfig config_;
  double wheel_rad_per_count_, joint_rad_per_count_;
  RateTracker wheel_, joint_;
  bool have_last_ = false;
  std::uint32_t last_time_us_ = 0;
  std::int32_t last_wheel_counts_ = 0, last_joint_counts_ = 0;
  std::int64_t wheel_total_ = 0, joint_total_ = 0;  // unwrapped counts since the last resync
  std::uint64_t resyncs_ = 0;
};

}  // namespace segway::hw
