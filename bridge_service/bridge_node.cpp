#include "bridge_node.h"

#include <algorithm>
#include <cstdio>
#include <type_traits>

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <nlohmann/json.hpp>

#include "observe/schema.h"
#include "segway.h"
#include "segwayPubSubTypes.h"
#include "timing/periodic.h"

namespace segway::bridge {

namespace {

/// An observer's reader: it may lag behind (a slow disk, a busy core) by up to this many
/// samples of a topic without losing one; the loop's own readers keep 1.
constexpr std::int32_t kObserverDepth = 1000;

/// The receive buffer the bridge asks for on its UDP sockets: the kernel caps it at
/// net.core.rmem_max (4 MiB here), which holds about half a second of the loop's datagrams at
/// 5 kHz, so that a bridge the real-time loop keeps off the CPU for a while loses nothing.
constexpr std::uint32_t kReceiveBuffer = 8u << 20;

dds::QosOverrides observer_qos() {
  dds::QosOverrides o;
  o.participant = [](dds::fdds::DomainParticipantQos& q) {
    for (auto& t : q.transport().user_transports)
      if (auto udp = std::dynamic_pointer_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(t)) {
        auto mine = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(*udp);  // not the profile's
        mine->receiveBufferSize = kReceiveBuffer;
        t = mine;
      }
  };
  o.reader = [](dds::fdds::DataReaderQos& q) {
    q.history().kind = dds::fdds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = kObserverDepth;
    q.resource_limits().max_samples = kObserverDepth;
    q.resource_limits().max_samples_per_instance = kObserverDepth;
    q.resource_limits().allocated_samples = kObserverDepth;
    // Not data-sharing: a writer that laps a reader's data-sharing pool can crash the reading
    // process in Fast DDS 2.9.1 (docs/faults.md); the loop's samples reach the bridge by UDP.
    q.data_sharing().off();
    // No deadline: the loop's deadlines are the loop's to count, not an observer's.
    q.deadline().period = eprosima::fastrtps::c_TimeInfinite;
  };
  return o;
}

std::uint64_t stamp_of(const msg::PlantState& s) { return static_cast<std::uint64_t>(s.stamp_ns()); }
std::uint64_t stamp_of(const msg::VoltageCommand& c) { return static_cast<std::uint64_t>(c.sent_ns()); }
std::uint64_t stamp_of(const msg::SafetyStatus& s) { return static_cast<std::uint64_t>(s.stamp_ns()); }
std::uint64_t stamp_of(const msg::DriveSetpoint& s) { return static_cast<std::uint64_t>(s.stamp_ns()); }
std::uint32_t seq_of(const msg::PlantState& s) { return static_cast<std::uint32_t>(s.seq()); }
std::uint32_t seq_of(const msg::VoltageCommand& c) { return static_cast<std::uint32_t>(c.command_seq()); }
std::uint32_t seq_of(const msg::SafetyStatus& s) { return static_cast<std::uint32_t>(s.states_seen()); }
std::uint32_t seq_of(const msg::DriveSetpoint& s) { return static_cast<std::uint32_t>(s.seq()); }

const char* const kBaseTopics[] = {nullptr, dds::kStateTopic, dds::kCommandTopic, dds::kSafetyTopic,
                                   dds::kSetpointTopic};

}  // namespace

std::vector<observe::ChannelInfo> loop_channels(const config::SegwayConfig& cfg) {
  const std::string idl(observe::segway_idl());
  const bool ros2 = cfg.dds.ros2_naming;
  return {
      {kStateChannel, service::topic_name(ros2, dds::kStateTopic), std::string(observe::kPlantStateSchema), idl},
      {kCommandChannel, service::topic_name(ros2, dds::kCommandTopic), std::string(observe::kVoltageCommandSchema), idl},
      {kSafetyChannel, service::topic_name(ros2, dds::kSafetyTopic), std::string(observe::kSafetyStatusSchema), idl},
      {kSetpointChannel, service::topic_name(ros2, dds::kSetpointTopic), std::string(observe::kDriveSetpointSchema), idl},
  };
}

/// Reads one topic and hands each valid sample to the sinks as its CDR payload.
class BridgeNode::Listener : public dds::CountingReaderListener {
 public:
  Listener(BridgeNode& node, std::uint32_t channel, std::vector<SampleSink*> sinks, logging::EventLog& events)
      : CountingReaderListener(kBaseTopics[channel], &events), node_(node), channel_(channel), sinks_(std::move(sinks)) {}
  std::atomic<std::uint64_t> received{0};
  std::uint32_t channel() const { return channel_; }

 protected:
  BridgeNode& node_;
  const std::uint32_t channel_;
  const std::vector<SampleSink*> sinks_;
  eprosima::fastrtps::rtps::SerializedPayload_t payload_;

  template <class T, class PubSub>
  void take_all(dds::fdds::DataReader* reader, T& sample, PubSub& type) {
    if (payload_.max_size == 0) payload_.reserve(type.m_typeSize);
    dds::fdds::SampleInfo info;
    while (reader->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      note_sample();
      const auto now = static_cast<std::uint64_t>(timing::realtime_ns());
      payload_.length = 0;
      payload_.pos = 0;
      if (!type.serialize(&sample, &payload_)) continue;
      received.fetch_add(1, std::memory_order_relaxed);
      if constexpr (std::is_same_v<T, msg::PlantState>) node_.saw_state(sample.plant_epoch(), sample.seq());
      for (SampleSink* sink : sinks_)
        sink->on_sample(channel_, seq_of(sample), now, stamp_of(sample), payload_.data, payload_.length);
    }
  }
};

namespace {

template <class PubSub>
class TopicListener : public BridgeNode::Listener {
 public:
  using Listener::Listener;
  void on_data_available(dds::fdds::DataReader* reader) override { take_all(reader, sample_, type_); }

 private:
  typename PubSub::type sample_;
  PubSub type_;
};

}  // namespace

void BridgeNode::saw_state(std::uint64_t epoch, std::uint64_t seq) {
  std::lock_guard<std::mutex> lock(epochs_mutex_);
  if (epochs_.empty() || epochs_.back().epoch != epoch) epochs_.push_back({epoch, seq, seq, 0, 0});
  EpochSeen& e = epochs_.back();
  // A backend fault's flagged last state is written again a few periods apart (the readers'
  // only word of why the stream ends): one state, however often it comes.
  if (e.states > 0 && seq == e.last_seq) {
    ++e.repeated;
    return;
  }
  e.first_seq = std::min(e.first_seq, seq);
  e.last_seq = std::max(e.last_seq, seq);
  ++e.states;
}

BridgeNode::BridgeNode(const config::SegwayConfig& cfg, const std::string& process, const std::string& identity,
                       std::vector<SampleSink*> sinks, logging::EventLog& events)
    : endpoints_(cfg, process, identity, observer_qos()) {
  listeners_.push_back(std::make_unique<TopicListener<msg::PlantStatePubSubType>>(*this, kStateChannel, sinks, events));
  readers_.push_back(endpoints_.state_reader(listeners_.back().get()));
  listeners_.push_back(
      std::make_unique<TopicListener<msg::VoltageCommandPubSubType>>(*this, kCommandChannel, sinks, events));
  readers_.push_back(endpoints_.command_reader(listeners_.back().get()));
  listeners_.push_back(
      std::make_unique<TopicListener<msg::SafetyStatusPubSubType>>(*this, kSafetyChannel, sinks, events));
  readers_.push_back(endpoints_.safety_reader(listeners_.back().get()));
  listeners_.push_back(
      std::make_unique<TopicListener<msg::DriveSetpointPubSubType>>(*this, kSetpointChannel, sinks, events));
  readers_.push_back(endpoints_.setpoint_reader(listeners_.back().get()));
}

BridgeNode::~BridgeNode() { stop(); }

void BridgeNode::stop() {
  for (dds::fdds::DataReader*& r : readers_) {
    endpoints_.participant().delete_reader(r);
    r = nullptr;
  }
  readers_.clear();
}

std::uint64_t BridgeNode::received(std::uint32_t channel) const {
  for (const auto& l : listeners_)
    if (l && l->channel() == channel) return l->received.load(std::memory_order_relaxed);
  return 0;
}

std::vector<EpochSeen> BridgeNode::epochs() const {
  std::lock_guard<std::mutex> lock(epochs_mutex_);
  return epochs_;
}

void BridgeNode::write_summary(nlohmann::json& j) const {
  nlohmann::json received = nlohmann::json::object();
  for (std::uint32_t c = kStateChannel; c <= kSetpointChannel; ++c) received[kBaseTopics[c]] = this->received(c);
  j["received"] = received;
  nlohmann::json runs = nlohmann::json::array();
  for (const EpochSeen& e : epochs()) {
    char epoch[17];
    std::snprintf(epoch, sizeof epoch, "%016llx", static_cast<unsigned long long>(e.epoch));
    runs.push_back({{"plant_epoch", epoch},
                    {"first_seq", e.first_seq},
                    {"last_seq", e.last_seq},
                    {"states", e.states},
                    {"repeated", e.repeated},
                    {"missing", std::int64_t(e.last_seq - e.first_seq + 1) - std::int64_t(e.states)}});
  }
  j["plant_runs"] = runs;
}

}  // namespace segway::bridge
