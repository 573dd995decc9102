#include "supervisor_node.h"

#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "loop/plant_state.h"
#include "service/runtime.h"
#include "timing/periodic.h"

namespace segway::supervisor {

class SupervisorNode::StateListener final : public dds::CountingReaderListener {
 public:
  StateListener(SupervisorNode& node, dds::EventSink sink) : CountingReaderListener(dds::kStateTopic, sink), node_(node) {}
  void on_data_available(dds::fdds::DataReader* reader) override {
    dds::fdds::SampleInfo info;
    while (reader->read_next_sample(&s_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      note_sample();
      const std::int64_t now = timing::monotonic_ns();
      const Vector6 x = loop::state_vector(s_);
      // Epoch, order, finiteness and the plant's fault flag (loop/state_stream.h).
      const loop::StreamStep seen = stream_.check(loop::state_header(s_));
      if (seen.restart) ++v_.restarts;
      if (seen.new_epoch) v_.backend_fault = false;  // that fault was the old run's (a SAFE_STOP it caused stays latched)
      if (seen.verdict == loop::StateVerdict::kBackwards || seen.verdict == loop::StateVerdict::kNonFinite) {
        // refused: the stream jumped back within one plant run, or not a state
        ++(seen.verdict == loop::StateVerdict::kBackwards ? v_.backwards : v_.non_finite);
        node_.state_view_.store(v_);
        continue;
      }
      v_.margin = node_.region_ ? node_.region_->margin(x) : NAN;
      v_.abs_phi_max = std::max(std::abs(x[kPhi1]), std::abs(x[kPhi2]));
      for (int i = 0; i < 6; ++i) v_.x[static_cast<std::size_t>(i)] = x[i];
      if (std::isfinite(v_.margin)) v_.max_margin = std::max(v_.max_margin, v_.margin);
      v_.in_command = s_.controller_id();
      v_.plant_digest = s_.config_digest();
      if (seen.verdict == loop::StateVerdict::kBackendFault) v_.backend_fault = true;
      v_.last_seq = s_.seq();
      v_.last_ns = now;
      if (!v_.any) v_.first_ns = now;
      v_.any = true;
      ++v_.states;
      node_.state_view_.store(v_);
    }
  }

 private:
  SupervisorNode& node_;
  msg::PlantState s_{};
  loop::StateStreamFilter stream_;  // listener thread only
  StateView v_{};                   // listener thread only: the copy it hands over
};

static_assert(kRiderConverging == msg::RIDER_CONVERGING && kRiderOutOfRange == msg::RIDER_OUT_OF_RANGE);

namespace {
/// A reason without its numbers: "near the edge of the strip (margin .)" is one kind.
std::string reason_kind(std::string reason) {
  std::erase_if(reason, [](char c) { return (c >= '0' && c <= '9') || c == '.'; });
  return reason;
}
}  // namespace

class SupervisorNode::CommandListener final : public dds::CountingReaderListener {
 public:
  CommandListener(SupervisorNode& node, dds::EventSink sink) : CountingReaderListener(dds::kCommandTopic, sink), node_(node) {}
  void on_data_available(dds::fdds::DataReader* reader) override {
    dds::fdds::SampleInfo info;
    while (reader->read_next_sample(&c_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      note_sample();
      ++v_.commands;
      if (!std::isfinite(c_.voltage()) || std::abs(c_.voltage()) > node_.cfg_.loop.max_command_v) {
        ++v_.bad;  // the plant rejects it too; it does not count as a live controller
        node_.command_view_.store(v_);
        continue;
      }
      const std::int64_t now = timing::monotonic_ns();
      const int slot = node_.controller_slot(c_.controller_id());
      if (slot < 0) {
        ++v_.unlisted;  // the plant rejects it too (unknown_controller)
        v_.unlisted_id = c_.controller_id();
        node_.command_view_.store(v_);
        continue;
      }
      count_answer();
      v_.controller_last_ns[static_cast<std::size_t>(slot)] = now;
      v_.controller_digest[static_cast<std::size_t>(slot)] = c_.config_digest();
      v_.rider_status[static_cast<std::size_t>(slot)] = c_.rider_status();
      v_.rider_kg[static_cast<std::size_t>(slot)] = c_.rider_estimate_kg();
      v_.last_ns = now;
      v_.any = true;
      node_.command_view_.store(v_);
    }
  }

 private:
  /// Answers per state (seq and stamp: a restarted plant reuses seqs), in a ring of the last
  /// 64 states: more answers than controllers configured is a writer too many.
  void count_answer() noexcept {
    Answers& a = answers_[c_.state_seq() % answers_.size()];
    if (a.seq != c_.state_seq() || a.stamp != c_.state_stamp_ns()) a = {c_.state_seq(), c_.state_stamp_ns(), 0};
    const int configured = std::max<int>(1, static_cast<int>(node_.cfg_.loop.controllers.size()));
    if (++a.count > configured) {
      v_.excess_seq = a.seq;
      v_.excess_count = a.count;
      ++v_.excess;
    }
  }
  struct Answers {
    std::uint64_t seq = ~0ULL;
    std::int64_t stamp = 0;
    int count = 0;
  };
  SupervisorNode& node_;
  msg::VoltageCommand c_{};
  std::array<Answers, 64> answers_{};  // listener thread only
  CommandView v_{};                    // listener thread only: the copy it hands over
};

SupervisorNode::SupervisorNode(const config::SegwayConfig& cfg, std::optional<ControllabilityRegion> region,
                               logging::EventLog& events)
    : cfg_(cfg),
      region_(std::move(region)),
      events_(events),
      monitor_(cfg.supervisor, cfg.loop.period_us * 1000LL),
      model_(cfg.plant),
      epoch_(service::random_epoch()),
      digest_(config::model_digest(cfg)) {
  const RecoveryTest test{.horizon = cfg_.supervisor.recovery_horizon_ms * 1e-3};
  if (region_) envelope_.emplace(model_, *region_, test, cfg_.supervisor.model_uncertainty);
  if (cfg_.controller.rider.online)
    rider_envelope_.emplace(cfg_.plant, cfg_.controller.rider, test, cfg_.supervisor.model_uncertainty);
  const dds::EventSink sink = &events_;
  safety_listener_ = std::make_unique<dds::CountingWriterListener>(dds::kSafetyTopic, sink);
  state_listener_ = std::make_unique<StateListener>(*this, sink);
  command_listener_ = std::make_unique<CommandListener>(*this, sink);
  command_listener_->gate_on(&state_listener_->counters);  // commands are due only while a plant publishes
  endpoints_ = std::make_unique<service::LoopEndpoints>(cfg_, "supervisor", "supervisor");
  safety_writer_ = endpoints_->safety_writer(safety_listener_.get());
  endpoints_->state_reader(state_listener_.get());
  endpoints_->command_reader(command_listener_.get());
}

SupervisorNode::~SupervisorNode() { endpoints_.reset(); }

int SupervisorNode::controller_slot(std::uint32_t id) const noexcept {
  for (std::size_t i = 0; i < cfg_.loop.controllers.size() && i < kMaxControllers; ++i)
    if (cfg_.loop.controllers[i] == id) return static_cast<int>(i);
  return -1;
}

void SupervisorNode::publish(const Observation& o, const StateView& sv, const CommandView& cv) {
  status_.mode(static_cast<std::uint8_t>(monitor_.mode()));
  std::memset(status_.reason().data(), 0, status_.reason().size());
  std::strncpy(status_.reason().data(), monitor_.reason().c_str(), status_.reason().size() - 1);
  status_.stamp_ns(o.now_ns);
  status_.last_state_seq(sv.last_seq);
  status_.controllability_margin(o.margin);
  status_.supervisor_epoch(epoch_);
  status_.reset_count(monitor_.reset_count());
  status_.config_digest(digest_);
  status_.states_seen(sv.states);
  status_.commands_seen(cv.commands);
  status_.state_deadline_misses(state_listener_->counters.deadline_missed.load());
  status_.command_deadline_misses(command_listener_->counters.deadline_missed.load());
  status_.liveliness_changes(state_listener_->counters.liveliness_changes.load() +
                             command_listener_->counters.liveliness_changes.load());
  status_.controller_in_command(sv.in_command);
  status_.controllers_alive(static_cast<std::uint32_t>(o.controllers_alive));
  safety_writer_->write(&status_);
  ++statuses_;
}

Observation SupervisorNode::observe(const StateView& sv, const CommandView& cv) {
  Observation o;
  o.now_ns = timing::monotonic_ns();
  o.any_state = sv.any;
  o.last_state_ns = sv.last_ns;
  o.first_state_ns = sv.first_ns;
  o.abs_phi_max = sv.abs_phi_max;
  o.plant_backend_fault = sv.backend_fault;
  o.controllers_configured = static_cast<int>(cfg_.loop.controllers.size());
  const std::int64_t alive_ns = config::alive_window_ns(cfg_.loop.period_us * 1000LL);
  for (std::size_t i = 0; i < cfg_.loop.controllers.size(); ++i) {
    const std::int64_t t = cv.controller_last_ns[i];
    const std::uint64_t d = cv.controller_digest[i];
    const bool alive = t > 0 && o.now_ns - t <= alive_ns;
    if (alive) ++o.controllers_alive;
    else if (o.silent_controller == 0) o.silent_controller = cfg_.loop.controllers[i];
    if (alive && d != 0 && d != digest_ && o.controller_digest_differs == 0)  // only while it answers
      o.controller_digest_differs = cfg_.loop.controllers[i];
  }
  o.plant_digest_differs = o.any_state && sv.plant_digest != 0 && sv.plant_digest != digest_;
  // The rider the controller in command answers for (the plant names it in its states).
  if (const int slot = controller_slot(sv.in_command); slot >= 0 && cv.controller_last_ns[static_cast<std::size_t>(slot)] > 0) {
    o.rider_status = cv.rider_status[static_cast<std::size_t>(slot)];
    o.rider_kg = cv.rider_kg[static_cast<std::size_t>(slot)];
  }
  // The margin and, beyond margin_safe_stop, whether the state comes back: against the
  // estimated rider once the controller in command's estimate has converged (inside the range
  // or at its end), against the configured one otherwise.
  // Which envelope judges is the one choice; the rest is the same for both.
  o.margin = sv.margin;
  const Vector6 x = Eigen::Map<const Vector6>(sv.x.data());  // the state of that margin
  const bool for_rider = rider_envelope_ && o.any_state && std::isfinite(o.rider_kg) && o.rider_kg > 0 &&
                         (o.rider_status == kRiderConverged || o.rider_status == kRiderOutOfRange);
  const RecoveryEnvelope* envelope = envelope_ ? &*envelope_ : nullptr;
  if (for_rider) {
    const std::size_t i = rider_envelope_->nearest(o.rider_kg);
    envelope = &rider_envelope_->envelope(i);
    o.margin = envelope->region().margin(x);
    o.margin_rider_kg = rider_envelope_->grid()[i];
    ++rider_judged_;
    if (std::isfinite(o.margin)) rider_max_margin_ = std::max(rider_max_margin_, o.margin);
  }
  if (envelope && std::isfinite(o.margin) && o.margin >= cfg_.supervisor.margin_safe_stop &&
      cfg_.supervisor.recovery_horizon_ms > 0) {
    o.recovering = envelope->recovers(x);
    rider_recovery_checks_ += for_rider;
    ++recovery_checks_;
    recovered_beyond_strip_ += o.recovering;
  }
  o.unlisted_commands = cv.unlisted;
  o.unlisted_controller = cv.unlisted_id;
  o.excess_answers = cv.excess;
  o.excess_state_seq = cv.excess_seq;
  o.excess_count = cv.excess_count;
  o.any_command = cv.any;
  o.last_command_ns = cv.last_ns;
  o.deadline_misses = state_listener_->counters.deadline_missed.load() + command_listener_->counters.deadline_missed.load();
  return o;
}

void SupervisorNode::report_peers(const Observation& o, std::uint64_t plant_digest) {
  if (o.controllers_configured > 1 && o.any_state && o.now_ns - o.last_state_ns < 100000000) {
    const bool full = o.controllers_alive == o.controllers_configured;
    if (!full && pair_full_) {
      ++standby_lost_;
      events_.emit("standby_lost", "\"silent_controller\":" + std::to_string(o.silent_controller) +
                                       ",\"alive\":" + std::to_string(o.controllers_alive));
    } else if (full && !pair_full_ && standby_lost_ > 0) {
      events_.emit("standby_back", "\"alive\":" + std::to_string(o.controllers_alive));
    }
    pair_full_ = full;
  }
  if (o.plant_digest_differs != plant_digest_reported_) {
    plant_digest_reported_ = o.plant_digest_differs;
    if (o.plant_digest_differs)
      events_.emit("config_mismatch", "\"service\":\"plant\",\"digest\":\"" + config::digest_hex(plant_digest) +
                                          "\",\"own_digest\":\"" + config::digest_hex(digest_) + "\"");
  }
  if (o.controller_digest_differs != controller_digest_reported_) {
    controller_digest_reported_ = o.controller_digest_differs;
    if (o.controller_digest_differs != 0)
      events_.emit("config_mismatch", "\"service\":\"controller\",\"controller_id\":" +
                                          std::to_string(o.controller_digest_differs) + ",\"own_digest\":\"" +
                                          config::digest_hex(digest_) + "\"");
  }
}

void SupervisorNode::report_mode(Mode m, Mode& previous, std::string& previous_kind, const Observation& o) {
  // Account time only while the plant is running (states fresher than 100 ms).
  if (o.any_state && o.now_ns - o.last_state_ns < 100000000)
    mode_seconds_[static_cast<int>(m)] += cfg_.supervisor.status_period_us * 1e-6;
  if (m != previous) {
    ++mode_changes_;
    events_.emit("mode_change", std::string("\"from\":\"") + mode_name(previous) + "\",\"to\":\"" + mode_name(m) +
                                    "\",\"reason\":\"" + logging::json_escape(monitor_.reason()) + "\"");
    if (m == Mode::kSafeStop) {
      safe_stop_reason_ = monitor_.reason();
      spdlog::error("SAFE_STOP: {}", monitor_.reason());
    } else {
      spdlog::info("{} -> {}: {}", mode_name(previous), mode_name(m), monitor_.reason());
    }
    previous = m;
    previous_kind = reason_kind(monitor_.reason());
  } else if (m == Mode::kDegraded && reason_kind(monitor_.reason()) != previous_kind) {
    // Still DEGRADED, for another reason: say so (numbers aside, or the margin would flood the log).
    previous_kind = reason_kind(monitor_.reason());
    events_.emit("degraded_reason", "\"reason\":\"" + logging::json_escape(monitor_.reason()) + "\"");
    spdlog::info("DEGRADED: {}", monitor_.reason());
  }
}

void SupervisorNode::run() {
  timing::PeriodicTimer timer(cfg_.supervisor.status_period_us * 1000LL);
  std::uint64_t resets_seen = 0;
  Mode previous = monitor_.mode();
  std::string previous_kind;
  events_.emit("mode", std::string("\"mode\":\"") + mode_name(previous) + "\",\"reason\":\"" +
                           logging::json_escape(monitor_.reason()) + "\"");
  StateView sv;
  CommandView cv;
  while (!service::stop_requested()) {
    if (service::reset_requests() != resets_seen) {
      resets_seen = service::reset_requests();
      monitor_.reset();
      events_.emit("reset", "\"reset_count\":" + std::to_string(monitor_.reset_count()));
      spdlog::warn("operator reset {}", monitor_.reset_count());
    }
    state_view_.load(sv);
    command_view_.load(cv);
    const Observation o = observe(sv, cv);
    report_peers(o, sv.plant_digest);
    const Mode m = monitor_.update(o);
    report_mode(m, previous, previous_kind, o);
    publish(o, sv, cv);
    timer.wait();
  }
}

service::RunResult SupervisorNode::result() const {
  if (!safe_stop_reason_.empty()) return {service::Outcome::kSafeStop, "SAFE_STOP latched: " + safe_stop_reason_};
  StateView sv;
  state_view_.load(sv);
  if (sv.states == 0) return {service::Outcome::kNoPeer, "no plant state seen: nothing was supervised"};
  return {service::Outcome::kServed, ""};
}

std::string SupervisorNode::summary_json() const {
  StateView sv;
  state_view_.load(sv);
  CommandView cv;
  command_view_.load(cv);
  nlohmann::json j;
  service::write_common_fields(j, "supervisor", result(), config::digest_hex(digest_), events_.dropped());
  j["final_mode"] = mode_name(monitor_.mode());
  j["final_reason"] = monitor_.reason();
  j["safe_stop_reason"] = safe_stop_reason_;
  j["mode_changes"] = mode_changes_;
  j["mode_seconds"] = {{"RUN", mode_seconds_[0]}, {"DEGRADED", mode_seconds_[1]}, {"SAFE_STOP", mode_seconds_[2]}};
  j["states_seen"] = sv.states;
  j["commands_seen"] = cv.commands;
  j["bad_commands"] = cv.bad;
  j["commands_unlisted_controller"] = cv.unlisted;
  j["states_answered_too_often"] = cv.excess;
  j["states_refused"] = {{"non_finite", sv.non_finite}, {"backwards", sv.backwards}};
  j["plant_restarts"] = sv.restarts;
  j["controller_in_command"] = sv.in_command;
  j["standby_lost"] = standby_lost_;
  j["statuses_published"] = statuses_;
  // The largest margin seen: null when no state was seen (a 0 would read as a safe run).
  j["max_margin"] = sv.states > 0 ? nlohmann::json(sv.max_margin) : nlohmann::json(nullptr);
  j["strip_available"] = region_.has_value();  // the strip, or the two-mode region
  j["region_modes"] = region_ ? nlohmann::json(region_->modes) : nlohmann::json(nullptr);
  j["recovery_checks"] = recovery_checks_;
  j["recovery_models"] = envelope_ ? nlohmann::json(envelope_->models()) : nlohmann::json(nullptr);
  j["recovering_beyond_strip"] = recovered_beyond_strip_;
  // The estimated rider's envelope: how often the margin was the rider's, its largest, and how
  // often a state beyond it was judged.
  j["rider_envelope"] = rider_envelope_ ? nlohmann::json{{"grid_kg", rider_envelope_->grid()},
                                                         {"judged", rider_judged_},
                                                         {"max_margin", rider_judged_ ? nlohmann::json(rider_max_margin_)
                                                                                       : nlohmann::json(nullptr)},
                                                         {"recovery_checks", rider_recovery_checks_}}
                                        : nlohmann::json(nullptr);
  service::write_endpoint_counts(j, {{dds::kStateTopic, &state_listener_->counters, true},
                                     {dds::kCommandTopic, &command_listener_->counters, true},
                                     {dds::kSafetyTopic, &safety_listener_->counters, false}});
  return j.dump(2) + "\n";
}

}  // namespace segway::supervisor
