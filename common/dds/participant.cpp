#include "dds/participant.h"

#include <cstdarg>
#include <cstdio>
#include <mutex>
#include <set>
#include <stdexcept>

#include <arpa/inet.h>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

#include <spdlog/spdlog.h>

#include "logging/logging.h"
#include "timing/periodic.h"

namespace segway::dds {

void load_profiles(const std::string& xml_file) {
  static std::mutex mutex;
  static std::set<std::string> loaded;
  const std::lock_guard<std::mutex> lock(mutex);
  if (loaded.count(xml_file)) return;
  if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(xml_file) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error("Fast DDS refused the QoS profile file '" + xml_file + "' (missing or not valid XML)");
  loaded.insert(xml_file);
}

namespace {
eprosima::fastrtps::rtps::Locator_t udpv4_locator(const std::string& key, const std::string& address) {
  in_addr a{};
  if (inet_pton(AF_INET, address.c_str(), &a) != 1)
    throw std::invalid_argument(key + ": must be an IPv4 address a.b.c.d (got '" + address + "')");
  eprosima::fastrtps::rtps::Locator_t l;
  l.kind = LOCATOR_KIND_UDPv4;
  l.port = 0;  // Fast DDS fills the well-known ports (initial peers: those of participant ids 0..3)
  eprosima::fastrtps::rtps::IPLocator::setIPv4(l, address);
  return l;
}
}  // namespace

fdds::DomainParticipantQos participant_qos(const std::string& family, const Network& net) {
  namespace rtps = eprosima::fastdds::rtps;
  fdds::DomainParticipantQos pqos;
  const std::string profile = family + ".participant";
  if (fdds::DomainParticipantFactory::get_instance()->get_participant_qos_from_profile(profile, pqos) !=
      ReturnCode_t::RETCODE_OK)
    throw std::invalid_argument("dds.profile: no participant profile '" + profile + "' in the loaded QoS files");
  if (!net.address.empty()) {
    const auto here = udpv4_locator("dds.address", net.address);
    // The profile's descriptors are shared with the XML registry: replace, never modify.
    bool any_udp = false;
    for (auto& t : pqos.transport().user_transports) {
      if (const auto udp = std::dynamic_pointer_cast<rtps::UDPv4TransportDescriptor>(t)) {
        auto copy = std::make_shared<rtps::UDPv4TransportDescriptor>(*udp);
        // Loopback too: Fast DDS sends to a peer on the same host (e.g. the discovery server
        // beside the supervisor) by 127.0.0.1, so a participant must also listen there.
        copy->interfaceWhiteList = {net.address, "127.0.0.1"};
        t = copy;
        any_udp = true;
      }
    }
    if (!any_udp)
      throw std::invalid_argument("dds.address: profile '" + profile +
                                  "' has no UDPv4 user transport to put on it (use a UDP family, e.g. udp)");
    auto& builtin = pqos.wire_protocol().builtin;
    builtin.metatrafficUnicastLocatorList.clear();
    builtin.metatrafficUnicastLocatorList.push_back(here);
    pqos.wire_protocol().default_unicast_locator_list.clear();
    pqos.wire_protocol().default_unicast_locator_list.push_back(here);
  }
  if (!net.peers.empty()) {
    auto& peers = pqos.wire_protocol().builtin.initialPeersList;
    peers.clear();
    for (std::size_t i = 0; i < net.peers.size(); ++i)
      peers.push_back(udpv4_locator("dds.peers[" + std::to_string(i) + "]", net.peers[i]));
  }
  if (!net.discovery_server.empty()) {
    auto& dc = pqos.wire_protocol().builtin.discovery_config;
    rtps::RemoteServerList_t servers;
    if (!rtps::load_environment_server_info(net.discovery_server, servers) || servers.empty())
      throw std::invalid_argument("dds.discovery_server: Fast DDS cannot read '" + net.discovery_server +
                                  "' as A:PORT[;B:PORT]");
    dc.discoveryProtocol = eprosima::fastrtps::rtps::DiscoveryProtocol_t::CLIENT;
    dc.m_DiscoveryServers = servers;
    pqos.wire_protocol().builtin.initialPeersList.clear();
  }
  return pqos;
}

void check_profiles(const std::string& xml_file, const std::string& family, const Network& net) {
  try {
    load_profiles(xml_file);
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(std::string("dds.qos_file: ") + e.what());
  }
  fdds::DomainParticipantQos pqos;
  if (fdds::DomainParticipantFactory::get_instance()->get_participant_qos_from_profile(family + ".participant", pqos) !=
      ReturnCode_t::RETCODE_OK)
    throw std::invalid_argument("dds.profile: no profile family '" + family + "' in '" + xml_file +
                                "' (its participant profile '" + family + ".participant' is missing)");
  (void)participant_qos(family, net);  // the addresses fit the family
  // Writer and reader profiles are looked up when the entities are created; a missing one
  // fails there with its name.
}

eprosima::fastrtps::Duration_t duration_ns(std::int64_t ns) {
  return eprosima::fastrtps::Duration_t(static_cast<std::int32_t>(ns / 1000000000),
                                        static_cast<std::uint32_t>(ns % 1000000000));
}

namespace {
/// Counts a miss; true when its event is worth posting (first few of an episode, then 1 in 100).
bool count_miss(EndpointCounters& k, std::uint32_t& total) noexcept {
  total = k.deadline_missed.fetch_add(1) + 1;
  const std::int64_t now = timing::monotonic_ns();
  const std::int64_t last = k.last_miss_ns.exchange(now);
  const std::uint32_t episode = now - last > 50000000 ? (k.episode_misses.store(1), 1U) : k.episode_misses.fetch_add(1) + 1;
  return episode <= 5 || episode % 100 == 0;
}

/// {"topic":"<topic>",<formatted fields>} into a stack buffer, then post it.
void post_event(logging::EventLog* sink, const std::string& topic, const char* event, const char* format,
                va_list args) noexcept {
  if (!sink) return;
  char buf[logging::EventLog::kMaxFields];
  int n = std::snprintf(buf, sizeof buf, "\"topic\":\"%s\"", topic.c_str());
  if (n > 0 && static_cast<std::size_t>(n) < sizeof buf - 1 && format && *format) {
    buf[n++] = ',';
    std::vsnprintf(buf + n, sizeof buf - static_cast<std::size_t>(n), format, args);
  }
  sink->post(event, buf);
}
}  // namespace

void CountingWriterListener::emit(const char* event, const char* format, ...) const noexcept {
  va_list args;
  va_start(args, format);
  post_event(sink_, topic_, event, format, args);
  va_end(args);
}
void CountingReaderListener::emit(const char* event, const char* format, ...) const noexcept {
  va_list args;
  va_start(args, format);
  post_event(sink_, topic_, event, format, args);
  va_end(args);
}

void CountingReaderListener::note_sample() noexcept {
  started_.store(true, std::memory_order_relaxed);
  const std::uint32_t missed = counters.deadline_missed.load(std::memory_order_relaxed);
  if (missed != misses_at_last_sample_) {
    misses_at_last_sample_ = missed;
    emit("resumed", R"("side":"reader","deadline_misses":%u)", missed);
  }
}

void CountingWriterListener::on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) {
  counters.matched.store(s.current_count);
  emit(s.current_count_change > 0 ? "matched" : "unmatched", R"("side":"writer","current_count":%d)", s.current_count);
}
void CountingWriterListener::on_offered_deadline_missed(fdds::DataWriter*, const fdds::OfferedDeadlineMissedStatus&) {
  if (counters.matched.load() <= 0) return;  // nobody to miss it
  if (gate_ && gate_->matched.load() <= 0) return;
  std::uint32_t n = 0;
  if (count_miss(counters, n)) emit("deadline_missed", R"("side":"writer","count":%u)", n);
}
void CountingWriterListener::on_offered_incompatible_qos(fdds::DataWriter*, const fdds::OfferedIncompatibleQosStatus& s) {
  emit("incompatible_qos", R"("side":"writer","policy_id":%u)", static_cast<unsigned>(s.last_policy_id));
}
void CountingWriterListener::on_liveliness_lost(fdds::DataWriter*, const fdds::LivelinessLostStatus& s) {
  counters.liveliness_changes.fetch_add(1);
  emit("liveliness_lost", R"("side":"writer","total":%d)", s.total_count);
}

void CountingReaderListener::on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& s) {
  counters.matched.store(s.current_count);
  emit(s.current_count_change > 0 ? "matched" : "unmatched", R"("side":"reader","current_count":%d)", s.current_count);
}
void CountingReaderListener::on_requested_deadline_missed(fdds::DataReader*,
                                                          const fdds::RequestedDeadlineMissedStatus&) {
  if (!started_.load() || counters.matched.load() <= 0) return;  // stream not running
  if (gate_ && gate_->matched.load() <= 0) return;
  std::uint32_t n = 0;
  if (count_miss(counters, n)) emit("deadline_missed", R"("side":"reader","count":%u)", n);
}
void CountingReaderListener::on_liveliness_changed(fdds::DataReader*, const fdds::LivelinessChangedStatus& s) {
  counters.liveliness_changes.fetch_add(1);
  emit("liveliness_changed", R"("side":"reader","alive":%d,"not_alive":%d)", s.alive_count, s.not_alive_count);
}
void CountingReaderListener::on_requested_incompatible_qos(fdds::DataReader*,
                                                           const fdds::RequestedIncompatibleQosStatus& s) {
  emit("incompatible_qos", R"("side":"reader","policy_id":%u)", static_cast<unsigned>(s.last_policy_id));
}

Participant::Participant(int domain, std::string family, const std::string& name, const Network& net)
    : family_(std::move(family)) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos pqos;
  try {
    pqos = participant_qos(family_, net);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
  pqos.name(name);
  if (!net.discovery_server.empty()) spdlog::info("DDS discovery: client of the discovery server(s) {}", net.discovery_server);
  if (!net.address.empty() || !net.peers.empty()) {
    std::string peers;
    for (const auto& p : net.peers) peers += (peers.empty() ? "" : ", ") + p;
    spdlog::info("DDS profile '{}' on address {}, initial peers [{}]", family_,
                 net.address.empty() ? "(the profile's)" : net.address, peers.empty() ? "the profile's" : peers);
  }
  participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(domain), pqos);
  if (!participant_) throw std::runtime_error("cannot create the DDS participant on domain " + std::to_string(domain));
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (!publisher_ || !subscriber_) {
    participant_->delete_contained_entities();
    factory->delete_participant(participant_);
    throw std::runtime_error("cannot create the DDS publisher/subscriber");
  }
}

Participant::~Participant() {
  if (!participant_) return;
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

fdds::Topic* Participant::topic(const std::string& name, fdds::TypeSupport type) {
  if (type.register_type(participant_) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error("cannot register the type of topic '" + name + "'");
  fdds::Topic* t = participant_->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (!t) throw std::runtime_error("cannot create topic '" + name + "'");
  return t;
}

fdds::DataWriter* Participant::writer(fdds::Topic* topic, const std::string& endpoint,
                                      fdds::DataWriterListener* listener, std::int64_t deadline_ns,
                                      std::int32_t ownership_strength) {
  const std::string profile = family_ + "." + endpoint;
  fdds::DataWriterQos q;
  if (publisher_->get_datawriter_qos_from_profile(profile, q) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error("no data_writer profile '" + profile + "' in the loaded QoS files");
  if (deadline_ns > 0) q.deadline().period = duration_ns(deadline_ns);
  if (ownership_strength >= 0) q.ownership_strength().value = static_cast<std::uint32_t>(ownership_strength);
  if (!data_sharing_) q.data_sharing().off();
  fdds::DataWriter* w = publisher_->create_datawriter(topic, q, listener, fdds::StatusMask::all());
  if (!w) throw std::runtime_error("cannot create the writer of '" + topic->get_name() + "' with profile '" + profile + "'");
  return w;
}

void Participant::delete_writer(fdds::DataWriter* writer) {
  if (writer && publisher_->delete_datawriter(writer) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error("cannot delete the writer of '" + writer->get_topic()->get_name() + "'");
}

void Participant::delete_reader(fdds::DataReader* reader) {
  if (reader && subscriber_->delete_datareader(reader) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error("cannot delete the reader of '" + reader->get_topicdescription()->get_name() + "'");
}

fdds::DataReader* Participant::reader(fdds::Topic* topic, const std::string& endpoint,
                                      fdds::DataReaderListener* listener, std::int64_t deadline_ns,
                                      fdds::StatusMask mask) {
  const std::string profile = family_ + "." + endpoint;
  fdds::DataReaderQos q;
  if (subscriber_->get_datareader_qos_from_profile(profile, q) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error("no data_reader profile '" + profile + "' in the loaded QoS files");
  if (deadline_ns > 0) q.deadline().period = duration_ns(deadline_ns);
  if (!data_sharing_) q.data_sharing().off();
  fdds::DataReader* r = subscriber_->create_datareader(topic, q, listener, mask);
  if (!r) throw std::runtime_error("cannot create the reader of '" + topic->get_name() + "' with profile '" + profile + "'");
  return r;
}

}  // namespace segway::dds
