// segway-board-sim: a motor-board emulator. Speaks the serial protocol of docs/hardware.md on
// a pseudo-terminal and runs the segway (CVODE, zero-order hold) in real time behind it, with
// the board's imperfections (encoder resolution, IMU noise and bias, PWM steps, delay, lost
// and corrupted frames) chosen on the command line.
//
// Threading: one thread. Between two sensor ticks it waits on the pty (ppoll) and handles what
// arrives (time-stamped on arrival); at each tick it integrates the past period with the
// voltage history that the commands made, and sends the SENSOR frame of the state at the tick.
// Nothing on that path allocates: fixed buffers, a fixed ring of pending commands, events via
// EventLog::post.
#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>
#include <optional>
#include <string>
#include <vector>

#include <spdlog/fmt/ranges.h>
#include <spdlog/spdlog.h>

#include "hardware/board_model.h"
#include "hardware/protocol.h"
#include "service/service.h"
#include "config/config.h"
#include "plant_scenario.h"
#include "sim/simulator.h"
#include "timing/periodic.h"

namespace {

using namespace segway;
using namespace segway::hw;

/// SIGUSR1s received: each starts a burst of corrupted SENSOR frames (--corrupt-burst).
std::atomic<std::uint32_t> g_bursts_requested{0};

/// A number >= 0, with a refusal that reads well ("--imu-noise: must be a number >= 0 (got -1)").
CLI::Validator non_negative() {
  return CLI::Validator(
      [](std::string& v) -> std::string {
        try {
          std::size_t used = 0;
          const double d = std::stod(v, &used);
          if (used == v.size() && std::isfinite(d) && d >= 0) return {};
        } catch (const std::exception&) {
        }
        return "must be a number >= 0 (got " + v + ")";
      },
      "NUMBER >= 0");
}

struct SimOptions {
  std::string link;
  std::uint32_t wheel_cpr = 8192;
  std::uint32_t joint_cpr = 16384;
  double imu_noise = 0;
  double imu_rate_noise = 0;
  double imu_bias = 0;
  std::uint32_t pwm_steps = 0;
  std::int64_t delay_us = 0;
  double drop_rate = 0;
  double corrupt_rate = 0;
  std::uint32_t corrupt_burst = 3;  ///< SENSOR frames corrupted after each SIGUSR1
  int watchdog_ms = 20;
  int protocol_version = kProtocolVersion;
  std::uint64_t seed = 1;
  bool free_run = false;  ///< integrate from start-up, not from the first enabled command
  double duration = 0;
  std::optional<plant::RiderStep> rider;  ///< --scenario rider:t=,m2= (t: the board's physics time)
};

/// The pseudo-terminal: master side owned here, the slave's path for the host.
class Pty {
 public:
  Pty() {
    fd_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd_ < 0) throw std::runtime_error(std::string("posix_openpt: ") + std::strerror(errno));
    if (::grantpt(fd_) != 0 || ::unlockpt(fd_) != 0) {
      const int e = errno;
      ::close(fd_);
      throw std::runtime_error(std::string("grantpt/unlockpt: ") + std::strerror(e));
    }
    const char* name = ::ptsname(fd_);
    if (!name) {
      ::close(fd_);
      throw std::runtime_error("ptsname failed");
    }
    slave_ = name;
    // Raw mode on the slave's settings (no echo, no line discipline, 8 bit): they belong to
    // the pty pair and stay while the master is open, whoever opens the slave later.
    const int s = ::open(slave_.c_str(), O_RDWR | O_NOCTTY);
    if (s < 0) {
      ::close(fd_);
      throw std::runtime_error("cannot open " + slave_ + ": " + std::strerror(errno));
    }
    termios t{};
    ::tcgetattr(s, &t);
    ::cfmakeraw(&t);
    ::cfsetispeed(&t, B921600);
    ::cfsetospeed(&t, B921600);
    const int rc = ::tcsetattr(s, TCSANOW, &t);
    ::close(s);
    if (rc != 0) {
      ::close(fd_);
      throw std::runtime_error("tcsetattr on " + slave_ + " failed");
    }
  }
  ~Pty() { ::close(fd_); }
  Pty(const Pty&) = delete;
  Pty& operator=(const Pty&) = delete;
  int fd() const { return fd_; }
  const std::string& slave() const { return slave_; }

 private:
  int fd_ = -1;
  std::string slave_;
};

/// A symlink to the slave, replacing a stale link; removed on destruction.
class Link {
 public:
  Link(const std::string& path, const std::string& target) : path_(path) {
    if (path_.empty()) return;
    std::error_code ec;
    const auto st = std::filesystem::symlink_status(path_, ec);
    if (std::filesystem::is_symlink(st)) {
      std::filesystem::remove(path_, ec);
    } else if (std::filesystem::exists(st)) {
      throw std::invalid_argument("--link: '" + path_ + "' exists and is not a symlink");
    }
    if (::symlink(target.c_str(), path_.c_str()) != 0)
      throw std::invalid_argument("--link: cannot create '" + path_ + "': " + std::strerror(errno));
  }
  ~Link() {
    if (!path_.empty()) ::unlink(path_.c_str());
  }
  Link(const Link&) = delete;
  Link& operator=(const Link&) = delete;

 private:
  std::string path_;
};

struct Counters {
  std::uint64_t frames_sent = 0, frames_dropped = 0, frames_corrupted = 0;
  std::uint64_t commands_received = 0, commands_ignored = 0, commands_overflow = 0;
  std::uint64_t hellos = 0, handshakes = 0, handshakes_refused = 0, heartbeats = 0, unexpected = 0;
  std::uint64_t watchdog_trips = 0, host_disconnects = 0;
  std::uint64_t tx_bytes_unsent = 0, tx_short_writes = 0;
  std::uint64_t overruns = 0, solver_failures = 0;
  std::uint64_t bursts = 0;  ///< corrupt bursts started (SIGUSR1)
};

class BoardSim {
 public:
  /// @param physics  the machine's own parameters: the config's plant, or with --plant-set.
  BoardSim(const config::SegwayConfig& cfg, const SegwayParams& physics, const SimOptions& o, const Pty& pty,
           logging::EventLog& events)
      : cfg_(cfg),
        o_(o),
        fd_(pty.fd()),
        events_(events),
        model_(physics),
        sim_(model_, cfg.simulation),
        after_model_(o.rider ? plant::after_rider_step(physics, *o.rider) : physics),
        after_sim_(after_model_, cfg.simulation),
        board_(BoardImperfections{.wheel_counts_per_rev = o.wheel_cpr,
                                  .joint_counts_per_rev = o.joint_cpr,
                                  .imu_angle_noise_rad = o.imu_noise,
                                  .imu_rate_noise_rad_s = o.imu_rate_noise,
                                  .imu_angle_bias_rad = o.imu_bias,
                                  .imu_rate_bias_rad_s = 0,
                                  .pwm_steps = o.pwm_steps,
                                  .supply_v = cfg.plant.motor.u0},
               o.seed),
        rng_(o.seed ^ 0x9E3779B97F4A7C15ull),
        default_period_ns_(std::int64_t(cfg.loop.period_us) * 1000) {}

  int run() {
    start_ns_ = timing::monotonic_ns();
    phys_ns_ = start_ns_;
    period_ns_ = default_period_ns_;
    next_tick_ns_ = start_ns_ + period_ns_;
    sim_.reset(0.0, cfg_.initial_state);
    active_ = &sim_;
    step_pending_ = o_.rider.has_value();
    held_ = !o_.free_run;
    note_extremes(sim_.state());
    const std::int64_t end_ns =
        o_.duration > 0 ? start_ns_ + static_cast<std::int64_t>(o_.duration * 1e9) : INT64_MAX;
    std::int64_t next_report_ns = start_ns_ + 1'000'000'000;
    while (!service::stop_requested()) {
      serve_until(next_tick_ns_);
      if (service::stop_requested()) break;
      const std::int64_t tick = next_tick_ns_;
      next_tick_ns_ += period_ns_;
      const std::int64_t now = timing::monotonic_ns();
      if (now > next_tick_ns_) {  // overran: skip the missed ticks, no burst
        const std::int64_t missed = (now - next_tick_ns_) / period_ns_ + 1;
        c_.overruns += static_cast<std::uint64_t>(missed);
        next_tick_ns_ += missed * period_ns_;
      }
      advance_to(tick);
      if (session_) send_sensor(tick);
      if (tick >= next_report_ns) {
        next_report_ns += 1'000'000'000;
        if (session_) {
          char f[200];
          std::snprintf(f, sizeof f, R"("sent":%llu,"dropped":%llu,"corrupted":%llu,"commands":%llu)",
                        ull(c_.frames_sent), ull(c_.frames_dropped), ull(c_.frames_corrupted),
                        ull(c_.commands_received));
          events_.post("frames", f);
        }
      }
      if (tick >= end_ns) break;
    }
    return service::kExitOk;
  }

  std::string summary_json() const {
    const Vector6& x = active_->state();
    const bool fell = max_phi1_ > kFallAngle || max_phi2_ > kFallAngle;
    std::ostringstream s;
    s.precision(9);
    s << "{\n";
    auto kv = [&](const char* k, auto v) { s << "  \"" << k << "\": " << v << ",\n"; };
    kv("frames_sent", c_.frames_sent);
    kv("frames_dropped", c_.frames_dropped);
    kv("frames_corrupted", c_.frames_corrupted);
    kv("corrupt_bursts", c_.bursts);
    kv("commands_received", c_.commands_received);
    kv("commands_ignored", c_.commands_ignored);
    kv("commands_overflow", c_.commands_overflow);
    kv("commands_lost", decoder_.counters().lost);
    kv("crc_errors", decoder_.counters().crc_errors);
    kv("framing_errors", decoder_.counters().framing_errors);
    kv("rx_bytes", decoder_.counters().bytes);
    kv("hellos", c_.hellos);
    kv("handshakes", c_.handshakes);
    kv("handshakes_refused", c_.handshakes_refused);
    kv("heartbeats", c_.heartbeats);
    kv("unexpected_packets", c_.unexpected);
    kv("watchdog_trips", c_.watchdog_trips);
    kv("host_disconnects", c_.host_disconnects);
    kv("tx_bytes_unsent", c_.tx_bytes_unsent);
    kv("tx_short_writes", c_.tx_short_writes);
    kv("overruns", c_.overruns);
    kv("max_step_us", static_cast<double>(max_step_ns_) * 1e-3);
    kv("solver_failures", c_.solver_failures);
    kv("protocol_version", o_.protocol_version);
    kv("sim_time", active_->time());
    kv("m1", active_->model().params().m1);
    kv("m2", active_->model().params().m2);
    kv("c0", active_->model().params().c0);
    if (o_.rider) kv("rider_step_at", std::isfinite(step_applied_at_) ? std::to_string(step_applied_at_) : "null");
    s << "  \"final_state\": [";
    for (int i = 0; i < 6; ++i) s << (i ? ", " : "") << x[i];
    s << "],\n";
    kv("max_abs_phi1", max_phi1_);
    kv("max_abs_phi2", max_phi2_);
    s << "  \"fell\": " << (fell ? "true" : "false") << "\n}\n";
    return s.str();
  }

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

  // --- the pty -------------------------------------------------------------------------

  /// Handles the pty until the deadline. While no host holds the slave open the master
  /// reports POLLHUP at once: then it only looks once per tick (no busy wait).
  void serve_until(std::int64_t deadline_ns) {
    for (;;) {
      const std::int64_t now = timing::monotonic_ns();
      if (now >= deadline_ns || service::stop_requested()) return;
      pollfd p{fd_, POLLIN, 0};
      const std::int64_t wait_ns = connected_ ? deadline_ns - now : 0;
      timespec ts{static_cast<time_t>(wait_ns / 1'000'000'000), static_cast<long>(wait_ns % 1'000'000'000)};
      const int r = ::ppoll(&p, 1, &ts, nullptr);
      if (r < 0) continue;  // EINTR: a signal; the loop looks at the stop flag
      if (p.revents & POLLIN) read_available();
      if (p.revents & (POLLHUP | POLLERR)) {
        if (connected_) disconnected();
        timing::sleep_until_ns(deadline_ns);
        return;
      }
      if (!connected_) {
        connected_ = true;
        events_.post("host_connected");
      }
    }
  }

  void read_available() {
    std::uint8_t buf[512];
    for (;;) {
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n > 0) {
        const std::int64_t arrival = timing::monotonic_ns();
        decoder_.feed(buf, static_cast<std::size_t>(n), [&](const Packet& p) { handle(p, arrival); });
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && errno == EIO && connected_) disconnected();
      return;  // EAGAIN, EIO or 0
    }
  }

  void disconnected() {
    connected_ = false;
    ++c_.host_disconnects;
    end_session();
    decoder_.reset();
    events_.post("host_disconnected");
  }

  void write_frame(const std::uint8_t* w, std::size_t n) {
    const ssize_t r = ::write(fd_, w, n);
    const std::size_t taken = r > 0 ? static_cast<std::size_t>(r) : 0;
    if (taken < n) {  // the pty is full or gone: never wait for it
      c_.tx_bytes_unsent += n - taken;
      ++c_.tx_short_writes;
    }
  }

  /// Sends a message now; SENSOR frames may be dropped or corrupted (after the CRC) on the way.
  void send(const Message& m, bool lossy) {
    std::uint8_t packet[kMaxPacket];
    std::uint8_t wire[kMaxFrame];
    const std::size_t n = serialize(m, tx_seq_.next(), packet, sizeof packet);
    if (lossy && o_.drop_rate > 0 && uniform_(rng_) < o_.drop_rate) {
      ++c_.frames_dropped;  // its seq is spent: the host sees the gap
      return;
    }
    const std::uint32_t bursts = g_bursts_requested.load(std::memory_order_relaxed);
    if (bursts != bursts_seen_) {  // a SIGUSR1: the next corrupt_burst SENSOR frames
      bursts_seen_ = bursts;
      burst_left_ = o_.corrupt_burst;
      ++c_.bursts;
    }
    const bool in_burst = lossy && burst_left_ > 0;
    if (in_burst) --burst_left_;
    if (in_burst || (lossy && o_.corrupt_rate > 0 && uniform_(rng_) < o_.corrupt_rate)) {
      std::uniform_int_distribution<std::size_t> at(0, n - 1);
      std::uniform_int_distribution<int> x(1, 255);
      packet[at(rng_)] ^= static_cast<std::uint8_t>(x(rng_));
      ++c_.frames_corrupted;
    }
    const std::size_t k = frame_packet(packet, n, wire, sizeof wire);
    write_frame(wire, k);
    if (lossy) ++c_.frames_sent;
  }

  // --- the protocol --------------------------------------------------------------------

  void handle(const Packet& p, std::int64_t arrival) {
    switch (p.type) {
      case MsgType::kHello: on_hello(std::get<Hello>(p.msg), arrival); break;
      case MsgType::kCommand: on_command(std::get<Command>(p.msg), arrival); break;
      case MsgType::kHeartbeat:
        ++c_.heartbeats;
        send(HeartbeatAck{.host_time_us = std::get<Heartbeat>(p.msg).host_time_us,
                          .board_time_us = board_time_us(arrival)},
             false);
        break;
      default: ++c_.unexpected; break;  // board→host types are not for a board
    }
  }

  void on_hello(const Hello& h, std::int64_t arrival) {
    ++c_.hellos;
    advance_to(arrival);  // the old session's physics up to now, then a fresh one
    end_session();
    const std::uint32_t period_us = (h.period_us >= 100 && h.period_us <= 1'000'000)
                                        ? h.period_us
                                        : static_cast<std::uint32_t>(default_period_ns_ / 1000);
    send(HelloAck{.protocol_version = static_cast<std::uint16_t>(o_.protocol_version),
                  .period_us = period_us,
                  .wheel_counts_per_rev = o_.wheel_cpr,
                  .joint_counts_per_rev = o_.joint_cpr,
                  .max_voltage_mv = board_.supply_mv()},
         false);
    char f[160];
    if (h.protocol_version != o_.protocol_version) {
      ++c_.handshakes_refused;
      std::snprintf(f, sizeof f, R"("host_version":%u,"board_version":%d)", unsigned(h.protocol_version),
                    o_.protocol_version);
      events_.post("handshake_refused", f);
      return;
    }
    ++c_.handshakes;
    session_ = true;
    watchdog_ns_ = std::int64_t(h.watchdog_ms != 0 ? h.watchdog_ms : o_.watchdog_ms) * 1'000'000;
    last_command_ns_ = arrival;
    period_ns_ = std::int64_t(period_us) * 1000;
    next_tick_ns_ = arrival + period_ns_;  // the first SENSOR one period after the ack
    std::snprintf(f, sizeof f, R"("version":%d,"period_us":%u,"watchdog_ms":%lld)", o_.protocol_version,
                  unsigned(period_us), static_cast<long long>(watchdog_ns_ / 1'000'000));
    events_.post("handshake", f);
  }

  void on_command(const Command& cmd, std::int64_t arrival) {
    ++c_.commands_received;
    advance_to(arrival);  // a watchdog trip due before this arrival happens first
    if (!session_) {  // no HELLO yet (or refused): ignored, and the host told once in a while
      ++c_.commands_ignored;
      if (arrival - last_protocol_fault_ns_ > 100'000'000) {
        last_protocol_fault_ns_ = arrival;
        send(Fault{.code = static_cast<std::uint8_t>(FaultCode::kProtocol), .board_time_us = board_time_us(arrival)},
             false);
      }
      return;
    }
    last_command_ns_ = arrival;
    // The watchdog guards a driven motor only: ENABLE arms it, ENABLE = 0 (the driver off, the
    // host's safe state) disarms it, so a host that stopped the motor and then takes its
    // time to close the port is not reported as a lost host.
    armed_ = (cmd.flags & kCommandEnable) != 0;
    if (tripped_) {
      tripped_ = false;
      events_.post("watchdog_clear");
    }
    if (pending_count_ == kPendingCapacity) {
      ++c_.commands_overflow;
      return;
    }
    pending_[(pending_head_ + pending_count_) % kPendingCapacity] =
        Pending{arrival + o_.delay_us * 1000, cmd.voltage_mv, (cmd.flags & kCommandEnable) != 0};
    ++pending_count_;
  }

  void end_session() {
    session_ = false;
    armed_ = false;
    tripped_ = false;
    pending_count_ = 0;
    demand_mv_ = 0;
    enable_ = false;
  }

  // --- the physics ---------------------------------------------------------------------

  double applied_voltage() { return board_.actuate(demand_mv_, session_ && enable_ && !tripped_); }

  /// Integrates from the last physics time to t, splitting at each command's effect and at
  /// a watchdog trip.
  void advance_to(std::int64_t t) {
    if (t <= phys_ns_) return;
    for (;;) {
      std::int64_t seg_end = t;
      int event = 0;  // 1: a pending command takes effect, 2: the watchdog trips
      if (pending_count_ > 0 && pending_[pending_head_].at_ns <= seg_end) {
        seg_end = pending_[pending_head_].at_ns;
        event = 1;
      }
      if (session_ && armed_ && !tripped_ && last_command_ns_ + watchdog_ns_ <= seg_end) {
        const std::int64_t trip_at = last_command_ns_ + watchdog_ns_;
        if (event == 0 || trip_at < seg_end) {
          seg_end = trip_at;
          event = 2;
        }
      }
      integrate_to(seg_end < phys_ns_ ? phys_ns_ : seg_end);
      if (event == 0) return;
      if (event == 1) {
        const Pending& c = pending_[pending_head_];
        demand_mv_ = c.voltage_mv;
        enable_ = c.enable;
        if (held_ && enable_ && !tripped_) {
          held_ = false;  // armed: from here the machine moves
          events_.post("released");
        }
        pending_head_ = (pending_head_ + 1) % kPendingCapacity;
        --pending_count_;
      } else {
        trip(seg_end);
      }
    }
  }

  void trip(std::int64_t at) {
    tripped_ = true;
    demand_mv_ = 0;
    enable_ = false;
    pending_count_ = 0;  // a command not yet in effect is not applied after a trip
    ++c_.watchdog_trips;
    send(Fault{.code = static_cast<std::uint8_t>(FaultCode::kWatchdog), .board_time_us = board_time_us(at)}, false);
    char f[96];
    std::snprintf(f, sizeof f, R"("board_time_us":%u,"watchdog_ms":%lld)", unsigned(board_time_us(at)),
                  static_cast<long long>(watchdog_ns_ / 1'000'000));
    events_.post("watchdog_trip", f);
  }

  void integrate_to(std::int64_t t) {
    if (t <= phys_ns_) return;
    if (held_) {  // on its stand: the initial state, whatever the time
      phys_ns_ = t;
      return;
    }
    const double u = applied_voltage();
    if (!solver_failed_) {
      double dt = double(t - phys_ns_) * 1e-9;
      const std::int64_t t0 = timing::monotonic_ns();
      StepStatus st = StepStatus::kOk;
      // A rider step inside dt splits it: up to it on the first model, on from it on the
      // second, the state carried over (no split within 1 ns of either end: CVODE cannot step
      // a few ulps, as in the simulated plant).
      if (step_pending_ && active_->time() + dt > o_.rider->t - 1e-9) {
        const double first = o_.rider->t - active_->time();
        if (first > 1e-9) st = active_->step(u, first), dt -= first;
        if (st == StepStatus::kOk) {
          after_sim_.reset(active_->time(), active_->state());
          active_ = &after_sim_;
          step_pending_ = false;
          step_applied_at_ = active_->time();
          events_.post("rider_step", "\"m2\":" + std::to_string(after_model_.params().m2));
        }
      }
      if (st == StepStatus::kOk && dt > 1e-9) st = active_->step(u, dt);
      max_step_ns_ = std::max(max_step_ns_, timing::monotonic_ns() - t0);
      if (st != StepStatus::kOk) {
        solver_failed_ = true;  // the state stays frozen; the protocol goes on
        ++c_.solver_failures;
        events_.post("solver_failure");
      } else {
        note_extremes(active_->state());
      }
    }
    phys_ns_ = t;
  }

  void note_extremes(const Vector6& x) {
    max_phi1_ = std::max(max_phi1_, std::abs(x[kPhi1]));
    max_phi2_ = std::max(max_phi2_, std::abs(x[kPhi2]));
  }

  void send_sensor(std::int64_t tick) {
    applied_voltage();  // the board model's applied_mv and MOTOR_ENABLED as of now
    SensorFrame f = board_.sense(active_->state(), board_time_us(tick));
    if (tripped_) f.status |= kStatusWatchdogTripped;
    if (solver_failed_) f.status |= kStatusFault;
    send(f, true);
  }

  const config::SegwayConfig& cfg_;
  SimOptions o_;
  int fd_;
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
  Counters c_;
  std::uint32_t bursts_seen_ = 0, burst_left_ = 0;

  std::int64_t default_period_ns_;
  std::int64_t period_ns_ = 0;
  std::int64_t start_ns_ = 0, phys_ns_ = 0, next_tick_ns_ = 0;
  bool connected_ = false;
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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "segway-board-sim: a motor-board emulator on a pseudo-terminal (protocol: docs/hardware.md). Prints the "
      "slave's path as the first line on stdout, then runs the segway of the config in real time behind it."};
  service::StandardOptions so;
  app.add_option("--config", so.config,
                 "YAML configuration file (plant, initial_state, loop.period_us); " + service::config_search_help());
  app.add_option("--set", so.sets, "override a config key: key.path=value (repeatable)");
  app.add_option("--log-level", so.log_level, "trace, debug, info, warn, error, critical, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
  app.add_option("--events", so.events_file,
                 "JSON-lines events: handshake, handshake_refused, watchdog_trip, watchdog_clear, host_connected, "
                 "host_disconnected, frames (each second), solver_failure");
  app.add_option("--summary", so.summary_file, "write a JSON summary of the run here at exit");
  SimOptions o;
  app.add_option("--link", o.link, "also make a symlink to the slave here (a stale link is replaced; removed at exit)");
  app.add_option("--wheel-cpr", o.wheel_cpr, "motor encoder counts per wheel revolution")
      ->check(CLI::Range(1u, 0xFFFFFFFFu))->capture_default_str();
  app.add_option("--joint-cpr", o.joint_cpr, "inter-link joint encoder counts per revolution")
      ->check(CLI::Range(1u, 0xFFFFFFFFu))->capture_default_str();
  app.add_option("--imu-noise", o.imu_noise, "standard deviation of the IMU angle noise [rad]")
      ->check(non_negative())->capture_default_str();
  app.add_option("--imu-rate-noise", o.imu_rate_noise, "standard deviation of the IMU rate noise [rad/s]")
      ->check(non_negative())->capture_default_str();
  app.add_option("--imu-bias", o.imu_bias, "IMU angle bias [rad]")->check(CLI::Range(-1.0, 1.0))->capture_default_str();
  app.add_option("--pwm-steps", o.pwm_steps, "PWM resolution: voltage in steps of supply/N (0: ideal)")
      ->check(CLI::Range(0u, 1000000u))->capture_default_str();
  app.add_option("--delay-us", o.delay_us,
                 "transport delay of the commands (host to board): a command acts this long after it arrives [us]")
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{1'000'000}))->capture_default_str();
  app.add_option("--drop-rate", o.drop_rate, "probability that a SENSOR frame is not sent (its seq is spent)")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--corrupt-rate", o.corrupt_rate,
                 "probability that a SENSOR frame gets one byte changed after its CRC was computed")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--corrupt-burst", o.corrupt_burst,
                 "on each SIGUSR1, this many SENSOR frames in a row get one byte changed after their CRC (a burst of "
                 "line noise, for fault runs); below plant.serial.frame_timeout_periods the loop rides through it, "
                 "at or above it the bridge ends on a backend fault, as it must")
      ->check(CLI::Range(1u, 100000u))->capture_default_str();
  app.add_option("--watchdog-ms", o.watchdog_ms, "command watchdog when the HELLO asks for 0 [ms]")
      ->check(CLI::Range(1, 65535))->capture_default_str();
  app.add_option("--protocol-version", o.protocol_version, "the protocol version this board speaks")
      ->check(CLI::Range(0, 65535))->capture_default_str();
  app.add_option("--seed", o.seed, "seed of the noise, drops and corruption")->capture_default_str();
  app.add_flag("--free-run", o.free_run,
               "let the physics run from start-up; by default the segway is held at the config's initial state "
               "(on its stand) until the first enabled COMMAND arms the motor");
  app.add_option("--duration", o.duration, "how long to run [s] (0: until SIGINT/SIGTERM)")
      ->check(non_negative())->capture_default_str();
  std::vector<std::string> plant_sets;
  app.add_option("--plant-set", plant_sets,
                 "the machine's own physics: a plant.* key of the board's segway only (key.path=value, repeatable), "
                 "e.g. plant.link2.mass=80, while the host's services keep the config's model");
  std::string scenario_text;
  app.add_option("--scenario", scenario_text,
                 "rider:t=T,m2=KG: the rider (the upper link) becomes KG at T s of the board's physics time (from its "
                 "release off the stand); pushes are the simulated plant's (segway-plant --scenario)");
  service::parse_or_exit(app, argc, argv);
  SegwayParams physics;

  const config::SegwayConfig cfg = service::load_or_exit(
      "segway-board-sim", so, [&](const config::SegwayConfig& c) {
        if (c.plant.motor.u0 > 32.767)  // SENSOR and COMMAND carry ±32767 mV
          throw std::invalid_argument("plant.motor.u0: the board protocol carries at most 32.767 V");
        if (o.delay_us * 1000 >= std::int64_t(o.watchdog_ms) * 1'000'000)
          throw std::invalid_argument("--delay-us: must be shorter than --watchdog-ms");
        physics = plant_sets.empty()
                      ? c.plant
                      : config::load_plant_overrides(service::find_config(so.config), so.sets, plant_sets);
        (void)SegwayModel(physics);  // refused here, naming the parameter
        const plant::PlantScenario sc = plant::parse_scenario(scenario_text);
        if (!sc.pushes.empty() || sc.signal_push)
          throw std::invalid_argument("--scenario " + scenario_text + ": the board emulator takes rider:t=,m2= only "
                                      "(pushes are segway-plant's)");
        o.rider = sc.rider;
        if (o.rider) (void)SegwayModel(plant::after_rider_step(physics, *o.rider));
      });
  service::install_signal_handlers();
  {
    struct sigaction sa {};
    sa.sa_handler = [](int) { g_bursts_requested.fetch_add(1, std::memory_order_relaxed); };
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;
    sigaction(SIGUSR1, &sa, nullptr);
  }
  int rc = service::kExitFailure;
  try {
    logging::EventLog events("board-sim", so.events_file);
    Pty pty;
    std::printf("%s\n", pty.slave().c_str());
    std::fflush(stdout);
    std::unique_ptr<Link> link;
    try {
      link = std::make_unique<Link>(o.link, pty.slave());
    } catch (const std::invalid_argument& e) {
      std::fprintf(stderr, "segway-board-sim: %s\n", e.what());
      logging::shutdown();
      return service::kExitUsage;
    }
    if (!plant_sets.empty())
      spdlog::warn("the board's segway differs from the config's model (--plant-set {}): m2 = {} kg, c0 = {} N*m/rad",
                   fmt::join(plant_sets, " "), physics.m2, physics.c0);
    if (o.rider) spdlog::info("scenario: the rider becomes {} kg at t = {} s of the board's physics", o.rider->m2, o.rider->t);
    BoardSim board(cfg, physics, o, pty, events);
    spdlog::info("board emulator on {} (protocol v{}, period {} us, wheel {} / joint {} counts per rev)",
                 pty.slave(), o.protocol_version, cfg.loop.period_us, o.wheel_cpr, o.joint_cpr);
    char f[256];
    std::snprintf(f, sizeof f, R"("pty":"%s","version":%d,"period_us":%d)",
                  logging::json_escape(pty.slave()).c_str(), o.protocol_version, cfg.loop.period_us);
    events.emit("start", f);
    rc = board.run();
    const std::string summary = board.summary_json();
    if (!so.summary_file.empty()) service::write_file(so.summary_file, summary);
    events.emit("stop");
    events.flush();
    spdlog::info("board emulator done");
  } catch (const std::exception& e) {
    spdlog::critical("segway-board-sim: {}", e.what());
    rc = service::kExitFailure;
  }
  logging::shutdown();
  return rc;
}
