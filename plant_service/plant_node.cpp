#include "plant_node.h"

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <thread>
#include <utility>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "rt/thread.h"
#include "service/runtime.h"
#include "timing/periodic.h"

namespace segway::plant {

namespace {
/// Upright and at rest, the definition of `stabilized` at the end of a run: both links
/// within this many degrees of upright, and turning slower than this [1/s].
constexpr double kSettledDeg = 1.0;
constexpr double kSettledRate = 0.05;
}  // namespace

// ---------------------------------------------------------------------------- listeners

// Listeners use read_next_sample, not take: see ControllerNode (take costs Fast DDS 2.9 a heap
// allocation per sample).
class PlantNode::CommandListener final : public dds::CountingReaderListener {
 public:
  CommandListener(PlantNode& node, dds::EventSink sink)
      : CountingReaderListener(dds::kCommandTopic, sink), node_(node) {}

  void on_data_available(dds::fdds::DataReader* reader) override {
    adoption.on_this_thread();  // the thread that delivers commands: real-time (tests watch it)
    dds::fdds::SampleInfo info;
    while (reader->read_next_sample(&sample_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      note_sample();
      const std::int64_t now = timing::monotonic_ns();
      const CommandSample c{sample_.voltage(), sample_.state_seq(), sample_.state_stamp_ns(), sample_.controller_id(),
                            sample_.config_digest()};
      ControllerSwitch sw;
      const std::uint64_t switches = node_.gate_.switches();
      const Verdict v = node_.gate_.offer(c, now, &sw);
      if (v == Verdict::kApplied) {
        node_.rtt_.record(now - c.state_stamp_ns);
        if (sample_.received_ns() > 0 && sample_.sent_ns() >= sample_.received_ns()) {
          node_.stage_to_controller_.record(sample_.received_ns() - c.state_stamp_ns);
          node_.stage_controller_.record(sample_.sent_ns() - sample_.received_ns());
          node_.stage_to_plant_.record(now - sample_.sent_ns());
        }
        node_.command_slot_.store(AcceptedCommand{c.voltage, now, c.state_seq, c.state_stamp_ns, c.controller_id});
        node_.wakeup_.post();
        if (node_.gate_.switches() != switches)
          emit("controller_switch",
               R"("from":%u,"to":%u,"state_seq":%llu,"gap_us":%.1f,"voltage_before":%.6g,"voltage_after":%.6g,"failback":%s,"why":"%s")",
               sw.from, sw.to, static_cast<unsigned long long>(sw.state_seq), static_cast<double>(sw.gap_ns) * 1e-3,
               sw.voltage_before, sw.voltage_after, sw.why == SwitchWhy::kFailback ? "true" : "false", switch_why_name(sw.why));
      } else if (v != Verdict::kStandby) {
        reject(v);
      }
    }
  }

 private:
  void reject(Verdict v) {
    const std::uint64_t n = node_.gate_.count(v);
    if (!logging::worth_reporting(n)) return;
    const double u = sample_.voltage();
    const auto seq = static_cast<unsigned long long>(sample_.state_seq());
    const auto count = static_cast<unsigned long long>(n);
    if (std::isfinite(u))
      emit("command_rejected", R"("reason":"%s","voltage":%.17g,"state_seq":%llu,"controller_id":%u,"count":%llu)",
           verdict_name(v), u, seq, sample_.controller_id(), count);
    else  // JSON has no NaN or infinity
      emit("command_rejected", R"("reason":"%s","voltage":null,"state_seq":%llu,"controller_id":%u,"count":%llu)",
           verdict_name(v), seq, sample_.controller_id(), count);
  }

  PlantNode& node_;
  msg::VoltageCommand sample_{};

 public:
  rt::FifoAdoption adoption;
};

int PlantNode::command_thread_tid() const noexcept { return command_listener_->adoption.tid(); }

class PlantNode::SafetyListener final : public dds::CountingReaderListener {
 public:
  SafetyListener(PlantNode& node, dds::EventSink sink)
      : CountingReaderListener(dds::kSafetyTopic, sink), node_(node) {}

  // The latch decides; this thread only reports (lock-free events, no logging) and wakes the
  // loop so that SAFE_STOP reaches the motor within the current period.
  void on_data_available(dds::fdds::DataReader* reader) override {
    adoption.on_this_thread();  // SAFE_STOP reaches the motor at the loop's class
    dds::fdds::SampleInfo info;
    while (reader->read_next_sample(&sample_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      note_sample();
      const LatchChange change = node_.latch_.offer(sample_.mode() == msg::MODE_SAFE_STOP,
                                                    sample_.supervisor_epoch(), sample_.reset_count());
      if (change == LatchChange::kLatched) {
        node_.wakeup_.post();
        const std::string_view reason(sample_.reason().data(), strnlen(sample_.reason().data(), sample_.reason().size()));
        char escaped[sizeof(msg::SafetyStatus{}.reason()) * 6 + 1];
        emit("safe_stop_latched", R"("reason":"%s")", logging::json_escape_to(escaped, sizeof escaped, reason));
      } else if (change == LatchChange::kCleared) {
        emit("safe_stop_cleared", R"("reset_count":%llu)", static_cast<unsigned long long>(sample_.reset_count()));
      }
      status_seen.store(true, std::memory_order_release);  // after the latch has it
    }
  }

  /// A first status has reached the latch: the loop knows whether it starts under SAFE_STOP.
  std::atomic<bool> status_seen{false};
  rt::FifoAdoption adoption;

 private:
  PlantNode& node_;
  msg::SafetyStatus sample_{};
};

// ---------------------------------------------------------------------------- node

PlantNode::PlantNode(const config::SegwayConfig& cfg, PlantBackend& backend, const PlantOptions& options,
                     logging::EventLog& events)
    : cfg_(cfg),
      backend_(backend),
      options_(options),
      events_(events),
      period_(cfg.loop.period_us * 1e-6),
      period_ns_(cfg.loop.period_us * 1000LL),
      epoch_(service::random_epoch()),
      digest_(config::model_digest(cfg)),
      gate_(GateConfig{.max_command_v = cfg.loop.max_command_v,
                       .timeout_ns = cfg.loop.command_timeout_us * 1000LL,
                       .lockstep = options.lockstep,
                       .controllers = cfg.loop.controllers,
                       .failback_states = static_cast<std::uint32_t>(cfg.loop.failback_states),
                       .config_digest = digest_},
            published_),
      rtt_(200000),
      telemetry_(1 << 16) {
  const dds::EventSink sink = &events_;
  state_listener_ = std::make_unique<dds::CountingWriterListener>(dds::kStateTopic, sink);
  command_listener_ = std::make_unique<CommandListener>(*this, sink);
  safety_listener_ = std::make_unique<SafetyListener>(*this, sink);
  // dds.housekeeping_normal: Fast DDS's own threads at normal scheduling; the two that deliver
  // commands and statuses take the process's class back on their first sample.
  rt::HousekeepingScope housekeeping(cfg.dds.housekeeping_normal);
  command_listener_->adoption.set({housekeeping.fifo_priority(), -1, false});
  safety_listener_->adoption.set({housekeeping.fifo_priority(), -1, false});
  // The same deadlines in lockstep (the controllers request them); a lockstep round trip is
  // far shorter than the deadline unless something stalls.
  endpoints_ = std::make_unique<service::LoopEndpoints>(cfg_, "plant", "plant");
  state_writer_ = endpoints_->state_writer(state_listener_.get());
  command_reader_ = endpoints_->command_reader(command_listener_.get());
  safety_reader_ = endpoints_->safety_reader(safety_listener_.get());
  housekeeping.restore();
  if (!options_.telemetry_file.empty()) telemetry_thread_ = std::thread([this] { telemetry_writer(); });
}

PlantNode::~PlantNode() {
  telemetry_done_.store(true);
  if (telemetry_thread_.joinable()) telemetry_thread_.join();
}

bool PlantNode::wait_for_peers() {
  const std::int64_t give_up = timing::monotonic_ns() + options_.match_timeout_ms * 1000000LL;
  auto controller = [&] {
    return !options_.wait_for_controller ||
           (command_listener_->counters.matched.load() > 0 && state_listener_->counters.matched.load() > 0);
  };
  // Its first status, not only the match: a plant that starts while the supervisor holds a
  // SAFE_STOP (a new plant run after a backend fault) must not drive a single period.
  auto supervisor = [&] {
    return !options_.wait_for_supervisor || (safety_listener_->counters.matched.load() > 0 &&
                                             safety_listener_->status_seen.load(std::memory_order_acquire));
  };
  while (!(controller() && supervisor())) {
    if (service::stop_requested()) {
      result_ = {service::Outcome::kStopped, "asked to stop while waiting for the peers: the loop never started"};
      return false;
    }
    if (timing::monotonic_ns() > give_up) {
      char why[96];
      std::snprintf(why, sizeof why, "no %s within %d ms",
                    !controller() ? "controller matched"
                    : safety_listener_->counters.matched.load() > 0 ? "status from the matched supervisor"
                                                                     : "supervisor matched",
                    options_.match_timeout_ms);
      spdlog::error("{}", why);
      result_ = {service::Outcome::kNoPeer, std::string(why) + ": the loop never started"};
      return false;
    }
    timing::sleep_until_ns(timing::monotonic_ns() + 5000000);
  }
  // Matching is seen on our side first; give the peers the same moment to see us.
  timing::sleep_until_ns(timing::monotonic_ns() + 200000000);
  return true;
}

void PlantNode::publish(std::uint64_t seq, const Measurement& m, double u, std::uint32_t flags, double rtt_us) {
  state_sample_.seq(seq);
  state_sample_.sim_time(m.t);
  for (int i = 0; i < 3; ++i) {
    state_sample_.phi()[i] = m.x[i];
    state_sample_.omega()[i] = m.x[3 + i];
  }
  state_sample_.applied_voltage(u);
  state_sample_.round_trip_ns(std::isnan(rtt_us) ? 0 : std::llround(rtt_us * 1e3));
  state_sample_.status_flags(flags);
  const std::int64_t stamp = m.stamp_ns;  // the backend's own stamp of the measurement
  state_sample_.stamp_ns(stamp);
  state_sample_.plant_epoch(epoch_);
  state_sample_.controller_id(gate_.in_command());
  state_sample_.config_digest(digest_);
  // Record the stamp before the state can be answered.
  published_.published(seq, stamp);
  state_writer_->write(&state_sample_);
  stage_publish_.record(timing::monotonic_ns() - stamp);
  ++states_published_;
}

void PlantNode::record(const Measurement& m, double u, double rtt_us, std::uint32_t flags) {
  max_abs_phi1_ = std::max(max_abs_phi1_, std::abs(m.x[kPhi1]));
  max_abs_phi2_ = std::max(max_abs_phi2_, std::abs(m.x[kPhi2]));
  if (!fell_ && fallen(m.x)) {
    fell_ = true;
    fell_under_safe_stop_ = latch_.latched();  // the motor was off by the supervisor's order
  }
  last_ = m;
  if (!options_.telemetry_file.empty())
    telemetry_.push(TelemetryRow{m.t, {m.x[0], m.x[1], m.x[2], m.x[3], m.x[4], m.x[5]}, u, rtt_us, flags});
}

void PlantNode::telemetry_writer() {
  rt::name_this_thread("telemetry");
  rt::leave_real_time();  // formatting rows is not real-time work (it held off the command receiver)
  std::ofstream out(options_.telemetry_file);
  if (!out) {
    spdlog::error("cannot write telemetry to {}", options_.telemetry_file);
    return;
  }
  out << "t,phi0,phi1,phi2,omega0,omega1,omega2,u,rtt_us,flags\n";
  char line[512];
  TelemetryRow r{};
  for (;;) {
    const bool done = telemetry_done_.load();
    while (telemetry_.pop(r)) {
      // Full precision: the lockstep test compares these rows with an offline run to 1e-9.
      std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.1f,%u\n", r.t, r.x[0], r.x[1],
                    r.x[2], r.x[3], r.x[4], r.x[5], r.u, r.rtt_us, r.flags);
      out << line;
    }
    if (done) break;
    timing::sleep_until_ns(timing::monotonic_ns() + 20000000);
  }
}

int PlantNode::run() {
  if (const std::string f = rt::apply_to_this_thread({options_.rt_priority, options_.cpu, options_.rt_priority > 0});
      !f.empty())
    spdlog::warn("loop thread: {}; running without it", f);
  const service::CpuLatencyHold pm_qos(cfg_.loop.cpu_dma_latency_us);
  const BackendSetup setup{cfg_.initial_state, period_ns_, cfg_.plant.motor.u0, options_.lockstep};
  BackendError err = backend_.configure(setup);
  if (err != BackendError::kNone) return refuse_backend("configure", err);
  result_ = {service::Outcome::kError, "the loop did not end"};
  spdlog::info("plant backend '{}' configured; waiting for {}{}", backend_.name(),
               options_.wait_for_controller ? "a controller" : "", options_.wait_for_supervisor ? " and the supervisor" : "");
  if (!wait_for_peers()) {
    backend_.deactivate();
    return service::exit_code(result_.outcome);
  }
  err = backend_.activate();
  if (err != BackendError::kNone) return refuse_backend("activate", err);
  events_.emit("loop_start", std::string("\"mode\":\"") + (options_.lockstep ? "lockstep" : "real_time") +
                                 "\",\"period_us\":" + std::to_string(cfg_.loop.period_us) + ",\"backend\":\"" +
                                 backend_.name() + "\"");
  spdlog::info("loop starts: {} at {} µs, backend {}", options_.lockstep ? "lockstep" : "real time", cfg_.loop.period_us,
               backend_.name());
  const std::int64_t t0 = timing::monotonic_ns();
  int rc = options_.lockstep ? run_lockstep() : run_real_time();
  wall_seconds_ = static_cast<double>(timing::monotonic_ns() - t0) * 1e-9;
  loop_ran_ = states_published_ > 0;
  backend_.deactivate();
  if (rc == service::kExitOk && fault_ == BackendError::kNone) result_ = loop_result();
  if (fault_ != BackendError::kNone) {
    spdlog::critical("the {} backend failed: {} ({}); the last state was flagged and no more are published",
                     backend_.name(), backend_error_name(fault_), fault_detail_);
    result_ = {service::Outcome::kBackendFault,
               std::string("the ") + backend_.name() + " backend failed: " + backend_error_name(fault_) + " (" +
                   fault_detail_ + ")"};
    // The flagged state is the readers' only word of why the stream ends, and it is sent best
    // effort: say it again a few periods apart, and keep the writer a moment longer, since a
    // reader served through shared memory loses a sample whose writer is deleted before the
    // reader's thread has taken it (seen: the supervisor missed it about one run in six).
    for (int i = 0; i < kFaultStateRepeats; ++i) {
      std::this_thread::sleep_for(std::chrono::nanoseconds(period_ns_));
      state_writer_->write(&state_sample_);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(kFaultLingerMs));
  }
  // End of the stream: readers see the state writer go at once, rather than a run of
  // missed deadlines while this process shuts down.
  endpoints_->participant().delete_writer(std::exchange(state_writer_, nullptr));
  // And stop listening, so the summary's counters are one consistent snapshot of the run.
  endpoints_->participant().delete_reader(std::exchange(command_reader_, nullptr));
  endpoints_->participant().delete_reader(std::exchange(safety_reader_, nullptr));
  events_.emit("loop_end", "\"states_published\":" + std::to_string(states_published_) + ",\"outcome\":\"" +
                              service::outcome_name(result_.outcome) + "\"");
  if (result_.outcome != service::Outcome::kStabilized)
    spdlog::warn("the run ended {}: {}", service::outcome_name(result_.outcome), result_.reason);
  return service::exit_code(result_.outcome);
}

service::RunResult PlantNode::loop_result() const {
  using service::Outcome;
  if (!loop_ran_) return {Outcome::kStopped, "the loop measured no state"};
  char why[200];
  // A fall after the supervisor's SAFE_STOP is what a stopped motor lets happen: the run ended
  // in the safe stop (the summary's fell says the rest). A fall under the controller is a fall.
  if (fell_ && !fell_under_safe_stop_) {
    std::snprintf(why, sizeof why, "a link passed horizontal (max |phi1| %.1f deg, max |phi2| %.1f deg)",
                  max_abs_phi1_ * kDegPerRad, max_abs_phi2_ * kDegPerRad);
    return {Outcome::kFell, why};
  }
  if (fell_)
    return {Outcome::kSafeStop, "the supervisor's SAFE_STOP was latched: 0 V applied, and then a link passed horizontal"};
  if (latch_.latched()) return {Outcome::kSafeStop, "the supervisor's SAFE_STOP was latched at the end: 0 V applied"};
  const double p1 = std::abs(last_.x[kPhi1]) * kDegPerRad, p2 = std::abs(last_.x[kPhi2]) * kDegPerRad;
  const double w1 = std::abs(last_.x[kOmega1]), w2 = std::abs(last_.x[kOmega2]);
  if (p1 < kSettledDeg && p2 < kSettledDeg && w1 < kSettledRate && w2 < kSettledRate) return {Outcome::kStabilized, ""};
  std::snprintf(why, sizeof why,
                "the end state (t = %.2f s) is not upright and at rest: |phi1| %.3g deg, |phi2| %.3g deg (< %.0f), "
                "|omega1| %.3g, |omega2| %.3g 1/s (< %.2f)",
                last_.t, p1, p2, kSettledDeg, w1, w2, kSettledRate);
  return {Outcome::kUnsettled, why};
}

int PlantNode::refuse_backend(const char* stage, BackendError err) {
  fault_ = err;
  std::snprintf(fault_detail_, sizeof fault_detail_, "%s", backend_.error_detail());
  char escaped[sizeof fault_detail_ * 6];
  events_.emit("backend_fault", std::string("\"backend\":\"") + backend_.name() + "\",\"stage\":\"" + stage +
                                    "\",\"error\":\"" + backend_error_name(err) + "\",\"detail\":\"" +
                                    logging::json_escape_to(escaped, sizeof escaped, fault_detail_) + "\"");
  spdlog::critical("the {} backend cannot {}: {} ({})", backend_.name(), stage, backend_error_name(err), fault_detail_);
  backend_.deactivate();
  // A setting the backend cannot use is a configuration refused, like any other.
  result_ = {err == BackendError::kConfig ? service::Outcome::kConfigError : service::Outcome::kBackendFault,
             std::string("the ") + backend_.name() + " backend cannot " + stage + ": " + backend_error_name(err) + " (" +
                 fault_detail_ + "): the loop never started"};
  return service::exit_code(result_.outcome);
}

int PlantNode::end_loop(BackendError err, std::uint64_t seq, const Measurement& m, std::uint32_t flags) noexcept {
  if (err == BackendError::kNone) return service::kExitOk;
  backend_.safe_state();
  ++backend_faults_;
  fault_ = err;
  std::snprintf(fault_detail_, sizeof fault_detail_, "%s", backend_.error_detail());
  // The last state of the run, flagged: the readers learn why the stream ends.
  flags |= msg::STATE_BACKEND_FAULT | (err == BackendError::kSolver ? msg::STATE_SOLVER_FAILURE : 0u);
  publish(seq + 1, m, 0.0, flags);
  // The event's fields must fit the lock-free record whole (a cut line is no JSON): the
  // detail is cut (at a character of its escaped text) to leave room for the rest.
  char escaped[logging::EventLog::kMaxFields - 120];
  char fields[logging::EventLog::kMaxFields];
  std::snprintf(fields, sizeof fields, R"("backend":"%s","stage":"loop","error":"%s","detail":"%s","state_seq":%llu)",
                backend_.name(), backend_error_name(err), logging::json_escape_to(escaped, sizeof escaped, fault_detail_),
                static_cast<unsigned long long>(seq + 1));
  events_.post("backend_fault", fields);
  return service::kExitBackendFault;
}

void PlantNode::write_command(const AcceptedCommand& c, double& u, std::uint32_t& flags, double& rtt_us,
                              BackendError& err) noexcept {
  u = clamp_to_bound(c.voltage, flags);
  rtt_us = static_cast<double>(c.arrival_ns - c.state_stamp_ns) * 1e-3;
  err = backend_.write(u);
  stage_apply_.record(timing::monotonic_ns() - c.arrival_ns);
}

double PlantNode::clamp_to_bound(double u, std::uint32_t& flags) noexcept {
  if (std::abs(u) > cfg_.plant.motor.u0) {  // the bound (6)
    flags |= msg::STATE_VOLTAGE_SATURATED;
    ++saturated_periods_;
    return saturate(u, cfg_.plant.motor.u0);
  }
  return u;
}

int PlantNode::run_real_time() {
  const std::int64_t timeout_ns = cfg_.loop.command_timeout_us * 1000LL;
  // The held voltage is written this long before the next measurement is due, when no new
  // command came in the period (one write per period: also the board's heartbeat).
  const std::int64_t guard_ns = std::min<std::int64_t>(period_ns_ / 5, 200000);
  Measurement m, next;
  BackendError err = backend_.read(m);
  if (err != BackendError::kNone) return end_loop(err, 0, m, 0);
  std::uint64_t seq = 0;
  double u = 0.0;                 // voltage being applied
  AcceptedCommand cmd{};          // newest valid command
  AcceptedCommand fresh{};
  std::uint64_t seen_version = command_slot_.version();
  bool have_command = false;
  std::uint32_t flags = 0;
  publish(seq, m, u, flags);
  record(m, u, NAN, flags);
  const double end_time = options_.duration > 0 ? m.t + options_.duration - 0.5 * period_ : INFINITY;
  std::int64_t prev_stamp = m.stamp_ns;
  while (!service::stop_requested() && m.t < end_time) {
    // 1. This period's voltage: the first new valid command as soon as it arrives.
    // Anchored to when the next measurement is due, not to this one's stamp: a measurement
    // read late (a late wake-up, a slow integration) must shorten the wait for its answer,
    // not push the write past the next tick, which costs the backend a whole period.
    const std::int64_t due = m.next_due_ns > 0 ? m.next_due_ns : m.stamp_ns + period_ns_;
    const std::int64_t write_deadline = due - guard_ns;
    flags = 0;
    double rtt_us = NAN;
    bool wrote = false;
    wakeup_.drain();  // posts already seen: the slot's version below tells what is new
    // A command answering an older state (it came late, after its own period's write) is
    // kept, not written at once: the answer to the state just published may still come, and
    // one write a period must carry the newest. It is written at the deadline if none does.
    bool late_pending = false;
    for (;;) {
      if (latch_.latched()) {
        backend_.safe_state();
        u = 0.0;
        flags |= msg::STATE_SAFE_STOP;
        wrote = true;
        ++safe_stop_periods_;
        break;
      }
      std::uint64_t version = seen_version;
      // Bounded: never spin behind a listener this thread may have preempted mid-write.
      const bool loaded = command_slot_.try_load(fresh, version);
      if (loaded && version != seen_version) {
        cmd = fresh;
        seen_version = version;
        have_command = true;
        if (cmd.state_seq >= seq) {  // the answer to this period's state
          write_command(cmd, u, flags, rtt_us, err);
          wrote = true;
          ++answered_periods_;
          break;
        }
        late_pending = true;
        continue;  // anything newer already there?
      }
      const std::int64_t now = timing::monotonic_ns();
      if (now >= write_deadline) break;
      if (!loaded) {  // a listener is mid-store: look again in a moment
        timing::sleep_until_ns(std::min(now + 20000, write_deadline));
        continue;
      }
      wakeup_.wait_until(write_deadline);
    }
    if (!wrote && late_pending && timing::monotonic_ns() - cmd.state_stamp_ns <= timeout_ns) {
      write_command(cmd, u, flags, rtt_us, err);  // the newest there is, late
      ++late_commands_;
      wrote = true;
    }
    if (!wrote) {
      if (!have_command || timing::monotonic_ns() - cmd.state_stamp_ns > timeout_ns) {
        u = 0.0;  // no fresh valid command: the motor is not driven
        flags |= msg::STATE_COMMAND_STALE;
        ++stale_periods_;
      } else {
        ++held_periods_;  // the last valid command, still fresh, held another period
      }
      err = backend_.write(u);
    }
    ++periods_decided_;
    if (err != BackendError::kNone) break;
    // 2. The next measurement: the backend paces the loop.
    err = backend_.read(next);
    if (err != BackendError::kNone) break;
    m = next;
    const std::int64_t gap = m.stamp_ns - prev_stamp;
    wakeup_late_.record(std::abs(gap - period_ns_));  // the measurement stream's jitter
    if (gap > period_ns_ + period_ns_ / 2) overruns_ += static_cast<std::uint64_t>((gap + period_ns_ / 2) / period_ns_ - 1);
    prev_stamp = m.stamp_ns;
    publish(++seq, m, u, flags, rtt_us);
    record(m, u, rtt_us, flags);
  }
  return end_loop(err, seq, m, flags);
}

int PlantNode::run_lockstep() {
  const long steps = options_.duration > 0 ? std::lround(options_.duration / period_) : -1;
  Measurement m;
  BackendError err = backend_.read(m);
  std::uint64_t seq = 0;
  AcceptedCommand cmd{};
  std::uint32_t flags = msg::STATE_LOCKSTEP;
  double u = 0.0;
  if (err == BackendError::kNone) {
    publish(seq, m, u, flags);
    record(m, u, NAN, flags);
  }
  while (err == BackendError::kNone && !service::stop_requested() && (steps < 0 || static_cast<long>(seq) < steps)) {
    // Wait for the answer to this state; best effort may lose one, so re-send now and then.
    const std::int64_t start = timing::monotonic_ns();
    std::int64_t resend = start + 50000000;
    for (;;) {
      if (command_slot_.version() > 0) {
        command_slot_.load(cmd);
        if (cmd.state_seq == seq) break;
      }
      const std::int64_t now = timing::monotonic_ns();
      if (service::stop_requested()) return service::kExitOk;
      if (now - start > options_.lockstep_timeout_ms * 1000000LL) {
        spdlog::error("lockstep: no answer to state {} within {} ms", seq, options_.lockstep_timeout_ms);
        result_ = {service::Outcome::kError, "lockstep: no answer to state " + std::to_string(seq) + " within " +
                                                 std::to_string(options_.lockstep_timeout_ms) + " ms"};
        return service::kExitFailure;
      }
      if (now > resend) {
        state_writer_->write(&state_sample_);
        resend = now + 50000000;
      }
      timing::sleep_until_ns(now + 20000);
    }
    flags = msg::STATE_LOCKSTEP;
    u = clamp_to_bound(cmd.voltage, flags);
    if (latch_.latched()) {
      u = 0.0;
      flags |= msg::STATE_SAFE_STOP;
      backend_.safe_state();
    } else {
      err = backend_.write(u);
    }
    const double rtt_us = static_cast<double>(cmd.arrival_ns - cmd.state_stamp_ns) * 1e-3;
    Measurement next;
    if (err == BackendError::kNone) err = backend_.read(next);
    if (err != BackendError::kNone) break;
    m = next;
    publish(++seq, m, u, flags, rtt_us);
    record(m, u, rtt_us, flags);
  }
  return end_loop(err, seq, m, flags);
}

std::string PlantNode::summary_json() const {
  using nlohmann::json;
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  // What the loop measured is null when it never ran: a 0 would read as a perfect run.
  auto measured = [&](double v) { return loop_ran_ ? num(v) : json(nullptr); };
  json j;
  service::write_common_fields(j, "plant", result_, config::digest_hex(digest_), events_.dropped());
  j["mode"] = options_.lockstep ? "lockstep" : "real_time";
  j["period_us"] = cfg_.loop.period_us;
  j["loop_ran"] = loop_ran_;
  j["stabilized"] = result_.outcome == service::Outcome::kStabilized;
  j["fell"] = loop_ran_ ? json(fell_) : json(nullptr);
  j["safe_stop"] = latch_.latched();
  j["safe_stop_events"] = latch_.latches();
  j["backend"] = backend_.summary();
  j["backend_fault"] = fault_ == BackendError::kNone ? nlohmann::json(nullptr)
                                                      : nlohmann::json{{"error", backend_error_name(fault_)},
                                                                       {"detail", fault_detail_}};
  j["max_abs_phi1_deg"] = measured(max_abs_phi1_ * kDegPerRad);
  j["max_abs_phi2_deg"] = measured(max_abs_phi2_ * kDegPerRad);
  j["final_state"] = !loop_ran_ ? json(nullptr)
                                : json{{"t", last_.t},
                                       {"phi0", last_.x[0]},
                                       {"phi1_deg", last_.x[1] * kDegPerRad},
                                       {"phi2_deg", last_.x[2] * kDegPerRad},
                                       {"omega0", last_.x[3]},
                                       {"omega1", last_.x[4]},
                                       {"omega2", last_.x[5]}};
  auto dist = [&](const rt::LatencyHistogram& h) {
    json d = {{"count", h.count()}};
    for (const auto& [name, q] : {std::pair{"p50", 0.5}, {"p90", 0.9}, {"p99", 0.99}, {"p999", 0.999}})
      d[name] = num(h.count() ? h.quantile_us(q) : NAN);
    d["max"] = num(h.count() ? h.max_us() : NAN);
    return d;
  };
  j["rtt_us"] = dist(rtt_);
  // The round trip's distribution, for plots: (quantile, µs) pairs.
  json qs = json::array();
  if (rtt_.count())
    for (const double q : {0.001, 0.01, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99, 0.995, 0.999})
      qs.push_back({q, rtt_.quantile_us(q)});
  j["rtt_us"]["quantiles"] = qs;
  j["stages_us"] = {{"plant_publish", dist(stage_publish_)},      {"to_controller", dist(stage_to_controller_)},
                    {"controller_work", dist(stage_controller_)}, {"to_plant", dist(stage_to_plant_)},
                    {"plant_apply", dist(stage_apply_)}};
  j["wakeup_jitter_us"] = dist(wakeup_late_);
  j["states_published"] = states_published_;
  j["plant_epoch"] = epoch_;
  j["commands_applied"] = gate_.count(Verdict::kApplied);
  j["commands_standby"] = gate_.count(Verdict::kStandby);
  j["commands_on_wire"] = gate_.received();
  json rejected = json::object();
  for (const Verdict v : {Verdict::kNonFinite, Verdict::kOutOfRange, Verdict::kUnknownController,
                          Verdict::kConfigMismatch, Verdict::kUnknownState, Verdict::kStale, Verdict::kOutOfOrder})
    rejected[verdict_name(v)] = gate_.count(v);
  j["commands_rejected"] = rejected;
  json by_controller = json::object();
  for (const auto& [id, n] : gate_.applied_by_controller()) by_controller[std::to_string(id)] = n;
  j["commands_applied_by_controller"] = by_controller;
  j["controller_switches"] = gate_.switches();
  j["controller_in_command"] = gate_.in_command();
  // The loop's own counters: null when it never ran (a 0 would read as a clean loop).
  auto loop_count = [&](std::uint64_t n) { return loop_ran_ ? json(n) : json(nullptr); };
  j["stale_periods"] = loop_count(stale_periods_);
  // Every period the loop decided a voltage for, by what it applied: the answer to its state,
  // a late answer to an older one, the last command held (still fresh), 0 V for want of a
  // fresh one (stale), or 0 V under SAFE_STOP. The five add up to `decided`. (Real time only:
  // in lockstep every period waits for its answer.)
  j["periods"] = loop_ran_ && !options_.lockstep
                     ? json{{"decided", periods_decided_}, {"answered", answered_periods_}, {"late", late_commands_},
                            {"held", held_periods_},       {"stale", stale_periods_},       {"safe_stop", safe_stop_periods_}}
                     : json(nullptr);
  j["late_commands_applied"] = loop_count(late_commands_);
  j["saturated_periods"] = loop_count(saturated_periods_);
  j["loop_overruns"] = loop_count(overruns_);
  j["backend_faults"] = backend_faults_;
  j["telemetry_rows_dropped"] = telemetry_.dropped();
  j["wall_seconds"] = wall_seconds_;  // 0 when the loop never ran: loop_ran says so
  service::write_endpoint_counts(j, {{dds::kStateTopic, &state_listener_->counters, false},
                                     {dds::kCommandTopic, &command_listener_->counters, true},
                                     {dds::kSafetyTopic, &safety_listener_->counters, true}});
  return j.dump(2) + "\n";
}

}  // namespace segway::plant
