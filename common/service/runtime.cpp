#include "service/runtime.h"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "segwayPubSubTypes.h"
#include "service/outcome.h"

namespace segway::service {

dds::Network network_of(const config::DdsConfig& d, std::string_view default_identity) {
  return {d.address, d.peers, d.discovery_server, d.security_pki,
          d.security_identity.empty() ? std::string(default_identity) : d.security_identity};
}

namespace {
std::unique_ptr<dds::Participant> make_participant(const config::SegwayConfig& cfg, std::string_view process,
                                                   std::string_view identity, dds::QosOverrides overrides) {
  dds::load_profiles(cfg.dds.qos_file);
  auto p = std::make_unique<dds::Participant>(cfg.dds.domain, cfg.dds.profile, "segway-" + std::string(process),
                                              network_of(cfg.dds, identity), std::move(overrides));
  p->set_data_sharing(cfg.dds.data_sharing);
  if (cfg.dds.data_sharing)
    spdlog::warn("dds.data_sharing is on: in Fast DDS 2.9.1 a data-sharing peer killed while it holds its "
                 "notification lock makes Fast DDS throw in this process, which ends it (docs/faults.md, \"A killed reader\")");
  return p;
}

/// A type support under the config's naming.
dds::fdds::TypeSupport named(bool ros2_naming, dds::fdds::TopicDataType* type) {
  dds::fdds::TypeSupport t(type);
  t->setName(type_name(ros2_naming, type->getName()).c_str());
  return t;
}
}  // namespace

std::string topic_name(bool ros2_naming, std::string_view base) {
  return (ros2_naming ? "rt/" : "") + std::string(base);
}

std::string type_name(bool ros2_naming, std::string_view scoped) {
  if (!ros2_naming) return std::string(scoped);
  const std::size_t last = scoped.rfind("::");
  if (last == std::string_view::npos) return std::string(scoped);
  return std::string(scoped.substr(0, last)) + "::dds_::" + std::string(scoped.substr(last + 2)) + "_";
}

LoopEndpoints::LoopEndpoints(const config::SegwayConfig& cfg, std::string_view process, std::string_view identity,
                             dds::QosOverrides overrides)
    : participant_(make_participant(cfg, process, identity, std::move(overrides))),
      loop_deadline_ns_(cfg.loop.deadline_us * 1000LL),
      safety_deadline_ns_(std::max<std::int64_t>(3LL * cfg.supervisor.status_period_us * 1000, 0)),
      setpoint_deadline_ns_(cfg.controller.drive.setpoint_timeout_ms * 1000000LL),
      ros2_naming_(cfg.dds.ros2_naming) {}

LoopEndpoints::~LoopEndpoints() = default;

dds::fdds::Topic* LoopEndpoints::topic(Topic t) {
  if (topics_[t]) return topics_[t];
  const auto make = [&](const char* base, dds::fdds::TopicDataType* type) {
    return topics_[t] = participant_->topic(topic_name(ros2_naming_, base), named(ros2_naming_, type));
  };
  switch (t) {
    case kState: return make(dds::kStateTopic, new msg::PlantStatePubSubType());
    case kCommand: return make(dds::kCommandTopic, new msg::VoltageCommandPubSubType());
    case kSafety: return make(dds::kSafetyTopic, new msg::SafetyStatusPubSubType());
    case kSetpoint: return make(dds::kSetpointTopic, new msg::DriveSetpointPubSubType());
    case kTopics: break;
  }
  throw std::logic_error("LoopEndpoints: no such topic");
}

dds::fdds::DataWriter* LoopEndpoints::state_writer(dds::fdds::DataWriterListener* l) {
  return participant_->writer(topic(kState), "state.writer", l, loop_deadline_ns_);
}
dds::fdds::DataReader* LoopEndpoints::state_reader(dds::fdds::DataReaderListener* l, dds::fdds::StatusMask mask) {
  return participant_->reader(topic(kState), "state.reader", l, loop_deadline_ns_, mask);
}
dds::fdds::DataWriter* LoopEndpoints::command_writer(dds::fdds::DataWriterListener* l, std::int32_t strength) {
  return participant_->writer(topic(kCommand), "command.writer", l, loop_deadline_ns_, strength);
}
dds::fdds::DataReader* LoopEndpoints::command_reader(dds::fdds::DataReaderListener* l) {
  return participant_->reader(topic(kCommand), "command.reader", l, loop_deadline_ns_);
}
dds::fdds::DataWriter* LoopEndpoints::safety_writer(dds::fdds::DataWriterListener* l) {
  return participant_->writer(topic(kSafety), "safety.writer", l, safety_deadline_ns_);
}
dds::fdds::DataReader* LoopEndpoints::safety_reader(dds::fdds::DataReaderListener* l) {
  return participant_->reader(topic(kSafety), "safety.reader", l, safety_deadline_ns_);
}
dds::fdds::DataWriter* LoopEndpoints::setpoint_writer(dds::fdds::DataWriterListener* l) {
  return participant_->writer(topic(kSetpoint), "setpoint.writer", l, setpoint_deadline_ns_);
}
dds::fdds::DataReader* LoopEndpoints::setpoint_reader(dds::fdds::DataReaderListener* l) {
  return participant_->reader(topic(kSetpoint), "setpoint.reader", l, setpoint_deadline_ns_);
}

void write_endpoint_counts(nlohmann::json& j, std::initializer_list<EndpointReport> endpoints) {
  nlohmann::json misses = nlohmann::json::object(), liveliness = nlohmann::json::object();
  for (const EndpointReport& e : endpoints) {
    misses[e.topic] = e.counters->deadline_missed.load();
    if (e.liveliness) liveliness[e.topic] = e.counters->liveliness_changes.load();
  }
  j["deadline_misses"] = misses;
  j["liveliness_changes"] = liveliness;
}

CpuLatencyHold::CpuLatencyHold(int latency_us) : request_(latency_us) {
  if (latency_us >= 0 && !request_.active())
    spdlog::warn("cannot hold a PM QoS request on /dev/cpu_dma_latency (needs root): idle CPUs may wake slowly");
}

Runtime::Runtime(std::string process, std::string description, std::string identity)
    : process_(std::move(process)), identity_(identity.empty() ? process_ : std::move(identity)),
      app_(std::move(description)) {
  add_standard_options(app_, options_);
}

void Runtime::ready() {
  const int priority = rt::DeferredRealtime::active_priority();
  if (priority == 0) return;
  if (start_up_->resume() != 0)
    spdlog::warn("cannot return every thread of the start-up to the real-time class (priority {})", priority);
  else
    spdlog::debug("start-up done at normal priority: its threads back at real-time priority {}", priority);
}

int Runtime::run(int argc, char** argv, const Body& body) {
  start_up_.emplace();  // at normal priority until ready() (rt::DeferredRealtime)
  parse_or_exit(app_, argc, argv);
  const std::string exe = "segway-" + process_;
  std::vector<std::pair<std::string, std::string>> outputs;
  for (const auto& [option, path] : outputs_) outputs.emplace_back(option, *path);
  const config::SegwayConfig cfg = load_or_exit(
      exe, options_,
      [&](const config::SegwayConfig& c) {
        if (check_) check_(c);
        dds::check_profiles(c.dds.qos_file, c.dds.profile, network_of(c.dds, identity_));
      },
      outputs);
  install_signal_handlers();
  int rc = kExitFailure;
  // A run that stops on an exception still leaves a summary that says so.
  const auto failed = [&](Outcome outcome, const char* why) {
    if (outcome == Outcome::kConfigError) {
      spdlog::critical("{}: config error: {}", exe, why);
      std::fprintf(stderr, "%s: config error: %s\n", exe.c_str(), why);
    } else {
      spdlog::critical("{}: {}", exe, why);
    }
    rc = record_failure(process_, options_.summary_file, {outcome, why});
  };
  try {
    logging::EventLog events(process_, options_.events_file);
    const Ran ran = body(cfg, events);
    rc = ran.exit_code;
    if (!options_.summary_file.empty() && !ran.summary.empty()) write_file(options_.summary_file, ran.summary);
    spdlog::info("{} done (exit {})", process_, rc);
  } catch (const std::invalid_argument& e) {
    failed(Outcome::kConfigError, e.what());
  } catch (const dds::SecurityRefused& e) {
    failed(Outcome::kConfigError, e.what());
  } catch (const std::exception& e) {
    failed(Outcome::kError, e.what());
  }
  logging::shutdown();
  return rc;
}

}  // namespace segway::service
