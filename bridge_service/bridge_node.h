#pragma once
/// @file
/// The bridge's DDS side: an ordinary participant that reads the loop's topics (segway/state,
/// segway/command, segway/safety, segway/setpoint) and hands every sample, as the CDR payload
/// Fast DDS has it (encapsulation header included), to its sinks: the live server and the
/// recorder. It writes no topic, so nothing reaches the loop through it; its readers take no
/// data-sharing and no deadline, and keep a deep history, so that a slow bridge loses its own
/// samples, not the loop's periods.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "config/config.h"
#include "logging/logging.h"
#include "observe/foxglove.h"
#include "service/runtime.h"

namespace segway::bridge {

/// Channel ids of the loop's topics, the same live and in recordings.
enum ChannelId : std::uint32_t { kStateChannel = 1, kCommandChannel = 2, kSafetyChannel = 3, kSetpointChannel = 4 };

/// The loop's topics as channels, named as the loop's participants name them (dds.ros2_naming
/// included), each with the project's IDL as its omgidl schema.
std::vector<observe::ChannelInfo> loop_channels(const config::SegwayConfig& cfg);

/// Where samples go. Called on Fast DDS's threads, one sample at a time.
class SampleSink {
 public:
  virtual ~SampleSink() = default;
  /// `log_time_ns`: when the bridge received it (CLOCK_REALTIME); `publish_time_ns`: the
  /// sample's own stamp (its writer's CLOCK_MONOTONIC); `sequence`: its seq where it has one.
  virtual void on_sample(std::uint32_t channel, std::uint32_t sequence, std::uint64_t log_time_ns,
                         std::uint64_t publish_time_ns, const std::uint8_t* data, std::size_t size) = 0;
};

/// The plant's state stream as the bridge saw it, per plant run (epoch).
struct EpochSeen {
  std::uint64_t epoch = 0;
  std::uint64_t first_seq = 0, last_seq = 0;
  std::uint64_t states = 0;    ///< distinct states of this epoch received
  std::uint64_t repeated = 0;  ///< samples that repeated the newest seq (the plant says a flagged last state again)
};

class BridgeNode {
 public:
  BridgeNode(const config::SegwayConfig& cfg, const std::string& process, const std::string& identity,
             std::vector<SampleSink*> sinks, logging::EventLog& events);
  ~BridgeNode();
  BridgeNode(const BridgeNode&) = delete;
  BridgeNode& operator=(const BridgeNode&) = delete;

  /// Deletes the readers: no sink is called once this returns.
  void stop();

  /// Samples received per channel (index: ChannelId).
  std::uint64_t received(std::uint32_t channel) const;
  /// The plant runs seen, the current one last.
  std::vector<EpochSeen> epochs() const;
  /// {"received": {topic: n}, "plant_runs": [{epoch, first_seq, last_seq, states, repeated, missing}]}.
  void write_summary(nlohmann::json& j) const;

  class Listener;

 private:
  /// A state of `epoch` with `seq` (the state listener's thread).
  void saw_state(std::uint64_t epoch, std::uint64_t seq);

  service::LoopEndpoints endpoints_;
  std::vector<std::unique_ptr<Listener>> listeners_;
  std::vector<dds::fdds::DataReader*> readers_;
  mutable std::mutex epochs_mutex_;
  std::vector<EpochSeen> epochs_;
};

}  // namespace segway::bridge
