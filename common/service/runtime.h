#pragma once
/// @file
/// The service runtime: what every process on the loop does before and after its own logic,
/// written once. A service's `main` names itself, adds its own options, and hands its body to
/// Runtime::run(); the runtime parses the standard options (service.h), loads and checks the
/// config (the DDS profile and network included, exit 2 on refusal), installs the signal
/// handlers, opens the event log, runs the body, writes the summary it returns, and turns an
/// exception into the project's exit code with a failure summary that says why.
///
/// The shape is the `Application` of Fast DDS's own examples and ros2_control_node's one
/// runtime for many plugins: the service is its own logic and nothing else.

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "config/config.h"
#include "dds/participant.h"
#include "logging/logging.h"
#include "rt/thread.h"
#include "service/service.h"

namespace segway::service {

/// The participant's place on the network, from the config's dds.* keys (address, peers,
/// discovery server, DDS Security), with `default_identity` when dds.security.identity is
/// empty: each process has its own identity in the PKI (make-pki.sh).
dds::Network network_of(const config::DdsConfig& dds, std::string_view default_identity);

/// A topic of the loop under the config's naming (dds.ros2_naming): `base` ("segway/state") as
/// it is, or with ROS 2's "rt/" before it.
std::string topic_name(bool ros2_naming, std::string_view base);
/// A type's name under the config's naming: the IDL's scoped name ("segway::msg::PlantState"),
/// or ROS 2's mapping of the interface package's message
/// ("segway::msg::dds_::PlantState_", as fastddsgen -typeros2 and rosidl name it).
std::string type_name(bool ros2_naming, std::string_view scoped);

/// The loop's participant and its endpoints, made in one place from the
/// config: each topic once with its type, each endpoint with its QoS profile
/// ("<family>.<topic>.writer|reader" in deploy/qos/) and its deadline: the state and command
/// topics the loop's (loop.deadline_us), the safety topic three status periods, the setpoint
/// the controller's setpoint timeout. A service asks for the endpoints it has; the listeners
/// are its own and must outlive this.
class LoopEndpoints {
 public:
  /// The participant of process `process` (its name on the wire "segway-<process>"), with DDS
  /// Security identity `identity` unless dds.security.identity names one: the config's QoS
  /// profiles loaded, the family's participant profile with network_of() applied, and
  /// data-sharing as configured.
  /// `overrides`: changes to its QoS after the profiles' (the bridge's observer readers).
  LoopEndpoints(const config::SegwayConfig& cfg, std::string_view process, std::string_view identity,
                dds::QosOverrides overrides = {});
  ~LoopEndpoints();
  LoopEndpoints(const LoopEndpoints&) = delete;
  LoopEndpoints& operator=(const LoopEndpoints&) = delete;

  dds::Participant& participant() { return *participant_; }

  dds::fdds::DataWriter* state_writer(dds::fdds::DataWriterListener* listener);
  /// `mask` as dds::Participant::reader (a WaitSet reader leaves data_available out).
  dds::fdds::DataReader* state_reader(dds::fdds::DataReaderListener* listener,
                                      dds::fdds::StatusMask mask = dds::fdds::StatusMask::all());
  /// `ownership_strength` -1: the profile's.
  dds::fdds::DataWriter* command_writer(dds::fdds::DataWriterListener* listener, std::int32_t ownership_strength = -1);
  dds::fdds::DataReader* command_reader(dds::fdds::DataReaderListener* listener);
  dds::fdds::DataWriter* safety_writer(dds::fdds::DataWriterListener* listener);
  dds::fdds::DataReader* safety_reader(dds::fdds::DataReaderListener* listener);
  dds::fdds::DataWriter* setpoint_writer(dds::fdds::DataWriterListener* listener);
  dds::fdds::DataReader* setpoint_reader(dds::fdds::DataReaderListener* listener);

 private:
  enum Topic { kState, kCommand, kSafety, kSetpoint, kTopics };
  dds::fdds::Topic* topic(Topic t);
  std::unique_ptr<dds::Participant> participant_;
  dds::fdds::Topic* topics_[kTopics] = {};
  std::int64_t loop_deadline_ns_, safety_deadline_ns_, setpoint_deadline_ns_;
  bool ros2_naming_;
};

/// One endpoint's counters in a summary: its topic, and whether its liveliness is reported
/// (readers: a writer's liveliness is its readers' to see).
struct EndpointReport {
  const char* topic;
  const dds::EndpointCounters* counters;
  bool liveliness;
};

/// The summary's tail every service shares: "deadline_misses" {topic: n} of every endpoint,
/// "liveliness_changes" {topic: n} of those that report it.
void write_endpoint_counts(nlohmann::json& j, std::initializer_list<EndpointReport> endpoints);

/// loop.cpu_dma_latency_us: holds the PM QoS request while it lives (-1: none), and warns when
/// it cannot (not root).
class CpuLatencyHold {
 public:
  explicit CpuLatencyHold(int latency_us);

 private:
  rt::CpuLatencyRequest request_;
};

/// What a body returns: the exit code and the summary JSON text (empty: none to write).
struct Ran {
  int exit_code = kExitOk;
  std::string summary;
};

class Runtime {
 public:
  /// `process` is the short name (plant, controller, supervisor, drive, flood): the event
  /// log's and the summaries' `process` and, as "segway-<process>", the executable's name in
  /// messages. `identity` is its DDS Security identity when dds.security.identity is empty
  /// (the process's name, but segway-drive is the `operator`).
  Runtime(std::string process, std::string description, std::string identity = {});

  /// Add the service's own options here before run().
  CLI::App& app() { return app_; }
  StandardOptions& options() { return options_; }
  const std::string& process() const { return process_; }
  const std::string& identity() const { return identity_; }
  /// "Exit codes: ..." for --help.
  void footer(const std::string& text) { app_.footer(text); }
  /// A check of the loaded config beside the runtime's own (the DDS profile and network);
  /// runs first, and may change what the body will use (it sees the service's options, parsed).
  void check(ConfigCheck check) { check_ = std::move(check); }
  /// An output file named by an option of the service's own: refused at start when it cannot
  /// be written, like --summary. `path` is read after parsing.
  void output(std::string option, const std::string& path) { outputs_.emplace_back(std::move(option), &path); }

  using Body = std::function<Ran(const config::SegwayConfig& cfg, logging::EventLog& events)>;

  /// Parses (--help exits 0, a bad argument 2), loads the config (refused: 2), installs the
  /// signal handlers, runs `body` with the event log open, writes its summary to --summary,
  /// and returns its exit code. An exception from the body: std::invalid_argument and
  /// dds::SecurityRefused are config errors (2), anything else an error (1); either leaves a
  /// failure summary naming it. Logging is shut down before it returns.
  int run(int argc, char** argv, const Body& body);

  /// The body calls this when its computing is done, before it makes its DDS participant: a
  /// process started in the real-time class (chrt) did everything until here at normal
  /// priority, nice -20 (rt::DeferredRealtime: a start-up computing at SCHED_FIFO held the
  /// kernel's workers off, and a serial line's bytes with them), and every thread made
  /// meanwhile now takes the class back. A body that never calls it runs at normal priority.
  void ready();

 private:
  std::optional<rt::DeferredRealtime> start_up_;
  std::string process_, identity_;
  CLI::App app_;
  StandardOptions options_;
  ConfigCheck check_;
  std::vector<std::pair<std::string, const std::string*>> outputs_;
};

}  // namespace segway::service
