#pragma once
/// @file
/// The motor board the emulator is, without its pseudo-terminal: the serial protocol of
/// docs/hardware.md (HELLO, COMMAND, HEARTBEAT in; SENSOR, FAULT, acks out), the command
/// watchdog, the transport delay, the machine's physics behind it (CVODE, zero-order hold, a
/// rider stepping on) and the board's imperfections. segway-board-sim drives it from its pty,
/// the tests directly. Nothing on the tick or receive path allocates: fixed buffers, a fixed
/// ring of pending commands, events via EventLog::post.

#include <cstdint>
#include <functional>
#include <optional>
#include <random>
#include <string>

#include "config/config.h"
#include "hardware/board_model.h"
#include "hardware/protocol.h"
#include "logging/logging.h"
#include "plant_scenario.h"
#include "sim/simulator.h"

namespace segway::hw {

/// What the emulated board is like and does wrong (segway-board-sim's options).
struct BoardOptions {
  std::uint32_t wheel_cpr = 8192;
  std::uint32_t joint_cpr = 16384;
  double imu_noise = 0;
  double imu_rate_noise = 0;
  double imu_bias = 0;
  std::uint32_t pwm_steps = 0;
  std::int64_t delay_us = 0;
  double drop_rate = 0;
  double corrupt_rate = 0;
  std::uint32_t corrupt_burst = 3;  ///< SENSOR frames corrupted after each request_corrupt_burst()
  int watchdog_ms = 20;
  int protocol_version = kProtocolVersion;
  std::uint64_t seed = 1;
  bool free_run = false;  ///< integrate from start-up, not from the first enabled command
  std::optional<plant::RiderStep> rider;  ///< --scenario rider:t=,m2= (t: the board's physics time)
};

/// What the board counted.
struct BoardCounters {
  std::uint64_t frames_sent = 0, frames_dropped = 0, frames_corrupted = 0;
  std::uint64_t commands_received = 0, commands_ignored = 0, commands_overflow = 0;
  std::uint64_t hellos = 0, handshakes = 0, handshakes_refused = 0, heartbeats = 0, unexpected = 0;
  std::uint64_t watchdog_trips = 0, host_disconnects = 0;
  std::uint64_t tx_bytes_unsent = 0, tx_short_writes = 0;
  std::uint64_t overruns = 0, solver_failures = 0;
  std::uint64_t bursts = 0;  ///< corrupt bursts started
};

class BoardEmulator {
 public:
  /// Takes bytes for the host and returns how many it took; the rest is lost (a full or gone
  /// link: the board never waits for it).
  using Transmit = std::function<std::size_t(const std::uint8_t* bytes, std::size_t n)>;

  /// @param physics  the machine's own parameters: the config's plant, or with --plant-set.
  BoardEmulator(const config::SegwayConfig& cfg, const SegwayParams& physics, const BoardOptions& o, Transmit tx,
                logging::EventLog& events);

  /// The board powers up at now_ns: the machine at the config's initial state, on its stand
  /// unless free_run; the first tick one period later.
  void start(std::int64_t now_ns);
  /// When the next tick is due (a HELLO moves it: the first SENSOR one period after the ack).
  std::int64_t next_tick_ns() const { return next_tick_ns_; }
  /// Runs the tick due at next_tick_ns(), at now_ns: the physics integrated to it and, in a
  /// session, its SENSOR frame sent; ticks missed by now_ns are skipped and counted as
  /// overruns. Returns the tick's time.
  std::int64_t tick(std::int64_t now_ns);
  /// Bytes from the host, arrived at arrival_ns.
  void receive(const std::uint8_t* bytes, std::size_t n, std::int64_t arrival_ns);
  /// The host closed the link: the session ends, the motor is off.
  void host_disconnected();
  /// The next corrupt_burst SENSOR frames get a byte changed after their CRC.
  void request_corrupt_burst();

  const BoardCounters& counters() const { return c_; }
  const Vector6& state() const { return active_->state(); }
  bool on_stand() const { return held_; }
  bool in_session() const { return session_; }
  std::string summary_json() const;

 private:
  static unsigned long long ull(std::uint64_t v) { return static_cast<unsigned long long>(v); }

  struct Pending {
    std::int64_t at_ns;
    std::int16_t voltage_mv;
    bool enable;
  };
  static constexpr std::size_t kPendingCapacity = 1024;

  std::uint32_t board_time_us(std::int64_t t_ns) const {
    return static_cast<std::uint32_t>(static_cast<std::uint64_t>((t_ns - start_ns_) / 1000));
  }
  /// Sends a message now; SENSOR frames may be dropped or corrupted (after the CRC) on the way.
  void send(const Message& m, bool lossy);
  void handle(const Packet& p, std::int64_t arrival);
  void on_hello(const Hello& h, std::int64_t arrival);
  void on_command(const Command& cmd, std::int64_t arrival);
  void end_session();
  double applied_voltage();
  /// Integrates from the last physics time to t, splitting at each command's effect and at
  /// a watchdog trip.
  void advance_to(std::int64_t t);
  void trip(std::int64_t at);
  void integrate_to(std::int64_t t);
  void note_extremes(const Vector6& x);
  void send_sensor(std::int64_t tick);

  const config::SegwayConfig& cfg_;
  BoardOptions o_;
  Transmit tx_;
  logging::EventLog& events_;
  SegwayModel model_;
  Simulator sim_;
  SegwayModel after_model_;  ///< the machine after the rider step (the same without one)
  Simulator after_sim_;
  Simulator* active_ = &sim_;
  bool step_pending_ = false;
  double step_applied_at_ = NAN;
  BoardModel board_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  FrameDecoder decoder_;
  SeqCounter tx_seq_;
  BoardCounters c_;
  std::uint32_t burst_left_ = 0;
  std::int64_t next_report_ns_ = 0;

  std::int64_t default_period_ns_;
  std::int64_t period_ns_ = 0;
  std::int64_t start_ns_ = 0, phys_ns_ = 0, next_tick_ns_ = 0;
  bool session_ = false;
  bool tripped_ = false;
  bool solver_failed_ = false;
  std::int64_t max_step_ns_ = 0;  ///< the longest integration call (the machine must keep up)
  bool armed_ = false;  ///< the last valid COMMAND of this session had ENABLE: the watchdog runs
  bool held_ = true;  ///< on its stand until armed (see --free-run)
  std::int64_t watchdog_ns_ = 0, last_command_ns_ = 0, last_protocol_fault_ns_ = INT64_MIN / 2;
  std::int16_t demand_mv_ = 0;
  bool enable_ = false;
  Pending pending_[kPendingCapacity] = {};
  std::size_t pending_head_ = 0, pending_count_ = 0;
  double max_phi1_ = 0, max_phi2_ = 0;
};

}  // namespace segway::hw
