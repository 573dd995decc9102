#include "board_emulator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "timing/periodic.h"

namespace segway::hw {

BoardEmulator::BoardEmulator(const config::SegwayConfig& cfg, const SegwayParams& physics, const BoardOptions& o,
                         Transmit tx, logging::EventLog& events)
  : cfg_(cfg),
    o_(o),
    tx_(std::move(tx)),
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

void BoardEmulator::start(std::int64_t now_ns) {
  start_ns_ = now_ns;
  phys_ns_ = start_ns_;
  period_ns_ = default_period_ns_;
  next_tick_ns_ = start_ns_ + period_ns_;
  next_report_ns_ = start_ns_ + 1'000'000'000;
  sim_.reset(0.0, cfg_.initial_state);
  active_ = &sim_;
  step_pending_ = o_.rider.has_value();
  held_ = !o_.free_run;
  note_extremes(sim_.state());
}

std::int64_t BoardEmulator::tick(std::int64_t now_ns) {
  const std::int64_t tick = next_tick_ns_;
  next_tick_ns_ += period_ns_;
  if (now_ns > next_tick_ns_) {  // overran: skip the missed ticks, no burst
    const std::int64_t missed = (now_ns - next_tick_ns_) / period_ns_ + 1;
    c_.overruns += static_cast<std::uint64_t>(missed);
    next_tick_ns_ += missed * period_ns_;
  }
  advance_to(tick);
  if (session_) send_sensor(tick);
  if (tick >= next_report_ns_) {
    next_report_ns_ += 1'000'000'000;
    if (session_) {
      char f[200];
      std::snprintf(f, sizeof f, R"("sent":%llu,"dropped":%llu,"corrupted":%llu,"commands":%llu)",
                    ull(c_.frames_sent), ull(c_.frames_dropped), ull(c_.frames_corrupted), ull(c_.commands_received));
      events_.post("frames", f);
    }
  }
  return tick;
}

void BoardEmulator::receive(const std::uint8_t* bytes, std::size_t n, std::int64_t arrival_ns) {
  decoder_.feed(bytes, n, [&](const Packet& p) { handle(p, arrival_ns); });
}

void BoardEmulator::host_disconnected() {
  ++c_.host_disconnects;
  end_session();
  decoder_.reset();
  events_.post("host_disconnected");
}

void BoardEmulator::request_corrupt_burst() {
  burst_left_ = o_.corrupt_burst;
  ++c_.bursts;
}

std::string BoardEmulator::summary_json() const {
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

void BoardEmulator::send(const Message& m, bool lossy) {
  std::uint8_t packet[kMaxPacket];
  std::uint8_t wire[kMaxFrame];
  const std::size_t n = serialize(m, tx_seq_.next(), packet, sizeof packet);
  if (lossy && o_.drop_rate > 0 && uniform_(rng_) < o_.drop_rate) {
    ++c_.frames_dropped;  // its seq is spent: the host sees the gap
    return;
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
  const std::size_t taken = tx_(wire, k);
  if (taken < k) {  // the link is full or gone: never wait for it
    c_.tx_bytes_unsent += k - taken;
    ++c_.tx_short_writes;
  }
  if (lossy) ++c_.frames_sent;
}

// --- the protocol --------------------------------------------------------------------

void BoardEmulator::handle(const Packet& p, std::int64_t arrival) {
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

void BoardEmulator::on_hello(const Hello& h, std::int64_t arrival) {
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

void BoardEmulator::on_command(const Command& cmd, std::int64_t arrival) {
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

void BoardEmulator::end_session() {
  session_ = false;
  armed_ = false;
  tripped_ = false;
  pending_count_ = 0;
  demand_mv_ = 0;
  enable_ = false;
}

// --- the physics ---------------------------------------------------------------------

double BoardEmulator::applied_voltage() {
  return board_.actuate(demand_mv_, session_ && enable_ && !tripped_);
}

void BoardEmulator::advance_to(std::int64_t t) {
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

void BoardEmulator::trip(std::int64_t at) {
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

void BoardEmulator::integrate_to(std::int64_t t) {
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

void BoardEmulator::note_extremes(const Vector6& x) {
  max_phi1_ = std::max(max_phi1_, std::abs(x[kPhi1]));
  max_phi2_ = std::max(max_phi2_, std::abs(x[kPhi2]));
}

void BoardEmulator::send_sensor(std::int64_t tick) {
  applied_voltage();  // the board model's applied_mv and MOTOR_ENABLED as of now
  SensorFrame f = board_.sense(active_->state(), board_time_us(tick));
  if (tripped_) f.status |= kStatusWatchdogTripped;
  if (solver_failed_) f.status |= kStatusFault;
  send(f, true);
}

}  // namespace segway::hw
