#include "controller_node.h"

#include <unistd.h>

#include <cmath>
#include <optional>

#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <nlohmann/json.hpp>

#include "rt/thread.h"
#include "loop/plant_state.h"
#include "service/runtime.h"
#include "timing/periodic.h"

namespace segway::controller {

static_assert(static_cast<int>(RiderOnline::Status::kConverging) == msg::RIDER_CONVERGING &&
              static_cast<int>(RiderOnline::Status::kConverged) == msg::RIDER_CONVERGED &&
              static_cast<int>(RiderOnline::Status::kOutOfRange) == msg::RIDER_OUT_OF_RANGE);

bool ControlStep::operator()(const msg::PlantState& state, msg::VoltageCommand& command) noexcept {
  const Vector6 x = loop::state_vector(state);
  if (!x.allFinite()) return false;
  // An identification run's known excitation, on top of whatever the law says (0 without).
  const double ex = excite_ ? excite_->voltage(state.sim_time(), x) : 0.0;
  if (drive_) {
    // The law answers the deviation from the reference motion, the bias u* holds its speed.
    const bool new_run = !have_prev_ || state.plant_epoch() != epoch_ || state.sim_time() < t_prev_;
    const double dt = new_run ? 0.0 : std::min(state.sim_time() - t_prev_, 0.1);
    have_prev_ = true;
    epoch_ = state.plant_epoch();
    t_prev_ = state.sim_time();
    const DriveStep d = drive_->step(x, dt, new_run, timing::monotonic_ns());
    const Vector6 deviation = x - d.reference;
    double u = d.bias + ex;
    if (rider_) {
      u += rider_->voltage(x, deviation, state.sim_time(), state.seq(), state.applied_voltage());
      command.rider_estimate_kg(rider_->estimate_kg());
      command.rider_status(static_cast<std::uint8_t>(rider_->status()));
    } else {
      u += law_.voltage(deviation);
    }
    command.voltage(saturate_ ? saturate(u, u0_) : u);
    command.reference_speed(drive_->reference().speed());
    command.reference_position(drive_->reference().position());
  } else if (rider_) {
    command.voltage(rider_->voltage(x, state.sim_time(), state.seq(), state.applied_voltage()) + ex);
    command.rider_estimate_kg(rider_->estimate_kg());
    command.rider_status(static_cast<std::uint8_t>(rider_->status()));
  } else {
    command.voltage(law_.voltage(x) + ex);
  }
  command.state_seq(state.seq());
  command.state_stamp_ns(state.stamp_ns());
  command.command_seq(++command_seq_);
  command.controller_id(controller_id_);
  command.config_digest(config_digest_);
  return true;
}

/// Setpoints to the drive: each checked, the newest handed over lock-free.
class ControllerNode::SetpointListener final : public dds::CountingReaderListener {
 public:
  SetpointListener(DriveInput& drive, dds::EventSink sink) : CountingReaderListener(dds::kSetpointTopic, sink), drive_(drive) {}
  void on_data_available(dds::fdds::DataReader* reader) override {
    dds::fdds::SampleInfo info;
    // read, not take, as the state reader does: with KEEP_LAST 1 a take makes Fast DDS 2.9
    // allocate on the next sample, and in listener dispatch this may be the control thread.
    while (reader->read_next_sample(&setpoint_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      note_sample();
      if (!drive_.offer(setpoint_, timing::monotonic_ns())) {
        const std::uint64_t n = drive_.rejected();
        if (logging::worth_reporting(n))
          emit("setpoint_rejected", R"("reason":"bad_mode_or_value","mode":%u,"seq":%llu,"count":%llu)",
               unsigned(setpoint_.mode()), static_cast<unsigned long long>(setpoint_.seq()),
               static_cast<unsigned long long>(n));
      }
    }
  }

 private:
  DriveInput& drive_;
  msg::DriveSetpoint setpoint_{};
};

class ControllerNode::StateListener final : public dds::CountingReaderListener {
 public:
  StateListener(ControllerNode& node, const ControlLaw& law, std::uint32_t id, std::uint64_t digest,
                std::int64_t start_ns, dds::EventSink sink, const ControllerOptions& o)
      : CountingReaderListener(dds::kStateTopic, sink), node_(node),
        step_(law, id, digest, o.rider, o.drive, o.u0, o.saturate, o.excite), digest_(digest), start_ns_(start_ns) {}

  void on_data_available(dds::fdds::DataReader* reader) override { process(reader); }

  /// The control path: every new state read, checked, answered.
  void process(dds::fdds::DataReader* reader) noexcept {
    dds::fdds::SampleInfo info;
    auto& k = node_.counters_;
    if (node_.adoption_.on_this_thread()) report_thread(node_.adoption_.tid());
    // read, not take: with KEEP_LAST 1 the sample stays until the next replaces it. Taking it
    // empties the instance, and Fast DDS 2.9 then allocates a map node to re-insert it on the
    // next sample: one heap allocation per state on the control path (measured by a test).
    while (reader->read_next_sample(&state_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      note_sample();
      ++k.states;
      // Epoch, order, finiteness and the plant's fault flag (loop/state_stream.h).
      const loop::StreamStep seen = stream_.check(loop::state_header(state_));
      if (seen.restart) ++k.plant_restarts;
      if (seen.verdict == loop::StateVerdict::kBackwards) {
        const std::uint64_t n = ++k.backwards_states;  // refused: the stream jumped back within one run
        if (logging::worth_reporting(n))
          emit("state_rejected", R"("reason":"backwards","seq":%llu,"last_seq":%llu,"count":%llu)",
               static_cast<unsigned long long>(state_.seq()), static_cast<unsigned long long>(stream_.last_seq()),
               static_cast<unsigned long long>(n));
        continue;
      }
      if (state_.config_digest() != 0 && state_.config_digest() != digest_) {
        k.plant_digest.store(state_.config_digest(), std::memory_order_relaxed);
        if (k.plant_digest_mismatches++ == 0)  // answered anyway: the plant decides, and counts
          emit("config_mismatch", R"("plant_digest":"%016llx","own_digest":"%016llx")",
               static_cast<unsigned long long>(state_.config_digest()), static_cast<unsigned long long>(digest_));
      }
      k.lost_states += seen.skipped;
      if (seen.verdict == loop::StateVerdict::kBackendFault) {
        // The plant's last word: it can no longer drive, nothing to answer. The plant
        // repeats this state so that best-effort readers get it; one event says so.
        if (k.plant_fault_states++ == 0)
          emit("plant_backend_fault", R"("seq":%llu)", static_cast<unsigned long long>(state_.seq()));
        continue;
      }
      command_.received_ns(timing::monotonic_ns());
      if (seen.verdict == loop::StateVerdict::kNonFinite || !step_(state_, command_)) {
        const std::uint64_t n = ++k.rejected_states;
        if (logging::worth_reporting(n))
          emit("state_rejected", R"("reason":"non_finite_state","seq":%llu,"count":%llu)",
               static_cast<unsigned long long>(state_.seq()), static_cast<unsigned long long>(n));
        continue;
      }
      command_.sent_ns(timing::monotonic_ns());
      if (node_.command_writer_ && node_.command_writer_->write(&command_)) {
        if (k.commands++ == 0)
          emit("first_command", R"("state_seq":%llu,"since_start_ms":%.3f)",
               static_cast<unsigned long long>(state_.seq()),
               static_cast<double>(timing::monotonic_ns() - start_ns_) * 1e-6);
      } else {
        ++k.write_failures;
      }
    }
  }

 private:
  /// The first time a thread runs the law (in listener mode it is Fast DDS's, and adoption_ has
  /// just given it the controller's real-time set-up): its scheduling, as the kernel has it,
  /// goes to the counters and an event.
  void report_thread(int tid) noexcept {
    auto& k = node_.counters_;
    k.control_thread_tid.store(tid, std::memory_order_relaxed);
    const rt::ThreadSched t = rt::this_thread_sched();
    k.control_thread_policy.store(t.policy, std::memory_order_relaxed);
    k.control_thread_priority.store(t.priority, std::memory_order_relaxed);
    k.control_thread_allowed_cpus.store(t.allowed_cpus, std::memory_order_relaxed);
    emit("control_thread", R"("tid":%d,"dispatch":"%s","policy":"%s","priority":%d,"cpu":%d,"allowed_cpus":%d)", tid,
         dispatch_name(node_.dispatch_), t.policy == SCHED_FIFO ? "SCHED_FIFO" : "SCHED_OTHER",
         t.priority, t.cpu, t.allowed_cpus);
  }

  ControllerNode& node_;
  ControlStep step_;
  const std::uint64_t digest_;
  const std::int64_t start_ns_;
  msg::PlantState state_{};
  msg::VoltageCommand command_{};
  loop::StateStreamFilter stream_;
};

ControllerNode::ControllerNode(const config::SegwayConfig& cfg, const ControlLaw& law,
                               const ControllerOptions& options, logging::EventLog& events)
    : events_(events), digest_(config::model_digest(cfg)), rider_(options.rider), excite_(options.excite), drive_(options.drive),
      dispatch_(options.dispatch) {
  const dds::EventSink sink = &events_;
  command_listener_ = std::make_unique<dds::CountingWriterListener>(dds::kCommandTopic, sink);
  state_listener_ = std::make_unique<StateListener>(
      *this, law, options.controller_id, digest_,
      options.process_start_ns ? options.process_start_ns : timing::monotonic_ns(), sink, options);
  command_listener_->gate_on(&state_listener_->counters);  // commands are due only while a plant publishes
  // dds.housekeeping_normal, in listener mode: Fast DDS's own threads at normal scheduling, and
  // the one that delivers the states takes the law's class on its first state. With a WaitSet
  // the delivering thread never calls us, so there they keep the process's class.
  std::optional<rt::HousekeepingScope> housekeeping;
  if (dispatch_ == Dispatch::kListener) housekeeping.emplace(cfg.dds.housekeeping_normal);
  endpoints_ = std::make_unique<service::LoopEndpoints>(cfg, "controller", "controller");
  // The writer exists before the reader, so the first state already has somewhere to go.
  command_writer_ = endpoints_->command_writer(command_listener_.get(), options.ownership_strength);
  if (options.drive) {
    // Setpoints before states: the first state of a drive already has its target.
    setpoint_listener_ = std::make_unique<SetpointListener>(*options.drive, sink);
    endpoints_->setpoint_reader(setpoint_listener_.get());
  }
  if (dispatch_ == Dispatch::kListener) {
    // The law runs on the Fast DDS thread that delivers the states: the listener applies the
    // priority and CPU to it when it first runs (adoption_); memory is locked here.
    // --rt-priority, or else the class the process was started with (chrt, the unit)
    adoption_.set({options.rt_priority > 0 ? options.rt_priority : housekeeping->fifo_priority(), options.cpu, false});
    if (options.rt_priority > 0 && options.lock_memory) setup_failures_ = rt::apply_to_this_thread({0, -1, true});
    state_reader_ = endpoints_->state_reader(state_listener_.get());
    return;
  }
  // The listener keeps counting deadlines, liveliness and matches; data goes to the WaitSet.
  dds::fdds::StatusMask mask = dds::fdds::StatusMask::all();
  mask >> dds::fdds::StatusMask::data_available();
  state_reader_ = endpoints_->state_reader(state_listener_.get(), mask);
  thread_ = std::thread([this, options] { control_thread(options); });
  while (!thread_ready_.load()) timing::sleep_until_ns(timing::monotonic_ns() + 100000);
}

void ControllerNode::control_thread(const ControllerOptions& options) {
  rt::name_this_thread("control");
  setup_failures_ =
      rt::apply_to_this_thread({options.rt_priority, options.cpu, options.rt_priority > 0 && options.lock_memory});
  dds::fdds::WaitSet waitset;
  dds::fdds::StatusCondition& condition = state_reader_->get_statuscondition();
  condition.set_enabled_statuses(dds::fdds::StatusMask::data_available());
  waitset.attach_condition(condition);
  waitset.attach_condition(stop_guard_);  // the destructor triggers it: no polling for stop_
  dds::fdds::ConditionSeq active;
  active.reserve(4);  // wait() fills it: no allocation on the loop
  thread_ready_.store(true);
  const eprosima::fastrtps::Duration_t forever = eprosima::fastrtps::c_TimeInfinite;
  // With spin_ns: sleep until spin_ns before the next state is due, then poll for it until
  // spin_ns after (a CPU that never idles there wakes no later than the data): the cost is a
  // core busy 2·spin_ns per period.
  const std::int64_t spin = options.spin_ns, period = options.period_ns;
  std::int64_t last_arrival = 0;
  while (!stop_.load(std::memory_order_relaxed)) {
    if (spin > 0 && last_arrival > 0) {
      const std::int64_t due = last_arrival + period;
      const std::int64_t sleep_ns = due - spin - timing::monotonic_ns();
      bool got = false;
      if (sleep_ns > 0 &&
          waitset.wait(active, eprosima::fastrtps::Duration_t(0, static_cast<std::uint32_t>(sleep_ns))) ==
              ReturnCode_t::RETCODE_OK)
        got = true;  // early: take it now (or the stop guard)
      if (stop_.load(std::memory_order_relaxed)) break;
      while (!got && timing::monotonic_ns() < due + spin) got = state_reader_->get_unread_count() > 0;
      if (got) {
        last_arrival = timing::monotonic_ns();
        state_listener_->process(state_reader_);
        ++spin_hits_;
        continue;
      }
      ++spin_misses_;  // late beyond the window: back to blocking
    }
    if (waitset.wait(active, forever) == ReturnCode_t::RETCODE_OK && !stop_.load(std::memory_order_relaxed)) {
      last_arrival = timing::monotonic_ns();
      state_listener_->process(state_reader_);
    }
  }
  waitset.detach_condition(stop_guard_);
  waitset.detach_condition(condition);
}

std::string ControllerNode::thread_setup_failures() const {
  const std::string late = rt::describe_setup_failures(adoption_.failures(), adoption_.setup());
  return setup_failures_.empty() ? late : late.empty() ? setup_failures_ : setup_failures_ + "; " + late;
}

ControllerNode::~ControllerNode() {
  stop_.store(true);
  stop_guard_.set_trigger_value(true);
  if (thread_.joinable()) thread_.join();
  // Stop callbacks before the writer goes: the participant deletes everything it contains.
  endpoints_.reset();
}

service::RunResult ControllerNode::result() const {
  if (counters_.states.load() == 0) return {service::Outcome::kNoPeer, "no plant state received: nothing was answered"};
  return {service::Outcome::kServed, ""};
}

std::string ControllerNode::summary_json() const {
  nlohmann::json j;
  service::write_common_fields(j, "controller", result(), config::digest_hex(digest_), events_.dropped());
  j["dispatch"] = dispatch_name(dispatch_);
  j["spin"] = {{"hits", spin_hits_.load()}, {"misses", spin_misses_.load()}};
  const int policy = counters_.control_thread_policy.load();
  j["control_thread"] = {{"tid", counters_.control_thread_tid.load()},
                         {"policy", policy < 0 ? "unknown" : policy == SCHED_FIFO ? "SCHED_FIFO" : "SCHED_OTHER"},
                         {"priority", counters_.control_thread_priority.load()},
                         {"allowed_cpus", counters_.control_thread_allowed_cpus.load()},
                         {"setup_failures", thread_setup_failures()}};
  if (rider_) {
    const double fit = rider_->fit_kg();
    j["rider"] = {{"online", true},
                  {"estimate_kg", rider_->estimate_kg()},
                  {"fit_kg", std::isfinite(fit) ? nlohmann::json(fit) : nlohmann::json(nullptr)},
                  {"converged", rider_->converged()},
                  {"updates", rider_->updates()},
                  {"range_kg", {rider_->law().grid().front(), rider_->law().grid().back()}}};
  } else {
    j["rider"] = {{"online", false}};
  }
  if (excite_) {
    j["excitation"] = {{"kind", excitation_kind_name(excite_->spec().kind)},
                       {"amplitude_v", excite_->spec().amplitude},
                       {"margin", excite_->spec().margin},
                       {"excited_states", excite_->excited()},
                       {"held_off_states", excite_->held_off()},
                       {"max_margin", excite_->max_margin()}};
  } else {
    j["excitation"] = nullptr;
  }
  if (drive_) {
    j["drive"] = {{"speed_limit", drive_->speed_limit()},
                  {"max_accel", drive_->reference().max_accel()},
                  {"setpoints", drive_->setpoints()},
                  {"setpoints_rejected", drive_->rejected()},
                  {"clips", drive_->clips()},
                  {"clipped_periods", drive_->clipped_periods()},
                  {"setpoints_lost", drive_->losses()},
                  {"setpoint_streams_ended", drive_->ends()},
                  {"max_reference_speed", drive_->max_reference_speed()},
                  {"reference_position", drive_->reference_position()},
                  {"reference_speed", drive_->reference_speed()}};
  }
  j["states_received"] = counters_.states.load();
  j["commands_sent"] = counters_.commands.load();
  j["plant_digest_mismatches"] = counters_.plant_digest_mismatches.load();
  j["states_rejected"] = counters_.rejected_states.load();
  j["states_backwards"] = counters_.backwards_states.load();
  j["states_plant_fault"] = counters_.plant_fault_states.load();
  j["plant_restarts"] = counters_.plant_restarts.load();
  j["states_lost"] = counters_.lost_states.load();
  j["write_failures"] = counters_.write_failures.load();
  service::write_endpoint_counts(j, {{dds::kStateTopic, &state_listener_->counters, true},
                                     {dds::kCommandTopic, &command_listener_->counters, false}});
  return j.dump(2) + "\n";
}

}  // namespace segway::controller
