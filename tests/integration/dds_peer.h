#pragma once
/// @file
/// A test-side DDS participant on the services' QoS profiles (deploy/qos): a rogue plant or
/// controller, an attacker, a probe. Topics by name, with their types and endpoint profiles.

#include <stdexcept>
#include <string>

#include "dds/network.h"
#include "dds/participant.h"
#include "segwayPubSubTypes.h"

namespace segway::test {

/// The type of each of the services' topics.
inline dds::fdds::TypeSupport type_of(const std::string& topic) {
  if (topic == dds::kStateTopic) return dds::fdds::TypeSupport(new msg::PlantStatePubSubType());
  if (topic == dds::kCommandTopic) return dds::fdds::TypeSupport(new msg::VoltageCommandPubSubType());
  if (topic == dds::kSetpointTopic) return dds::fdds::TypeSupport(new msg::DriveSetpointPubSubType());
  if (topic == dds::kSafetyTopic) return dds::fdds::TypeSupport(new msg::SafetyStatusPubSubType());
  throw std::invalid_argument("no such topic: " + topic);
}

/// "segway/state" -> "state.<kind>", the endpoint profile of that topic.
inline std::string endpoint_of(const std::string& topic, const char* kind) {
  return topic.substr(topic.find('/') + 1) + "." + kind;
}

struct Peer {
  dds::CountingWriterListener listener;  // first: outlives the participant
  dds::Participant participant;
  dds::fdds::Topic* writes;  ///< the topic writer() writes ("" at construction: none)

  Peer(int domain, const std::string& family, const std::string& name, const std::string& writes_topic,
       const dds::Network& net = {})
      : listener((dds::load_profiles(SEGWAY_SOURCE_DIR "/deploy/qos/segway_qos.xml"), writes_topic), nullptr),
        participant(domain, family, name, net),
        writes(writes_topic.empty() ? nullptr : participant.topic(writes_topic, type_of(writes_topic))) {}

  dds::fdds::DataWriter* writer(std::int64_t deadline_ns, std::int32_t ownership_strength = -1) {
    return participant.writer(writes, endpoint_of(writes->get_name(), "writer"), &listener, deadline_ns, ownership_strength);
  }
  dds::fdds::DataReader* reader(const std::string& topic, dds::fdds::DataReaderListener* l = nullptr) {
    return participant.reader(participant.topic(topic, type_of(topic)), endpoint_of(topic, "reader"), l, 0);
  }
};

}  // namespace segway::test
