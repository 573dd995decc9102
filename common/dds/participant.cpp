#include "dds/participant.h"

#include <cstdarg>
#include <cstdio>
#include <stdexcept>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastrtps/attributes/PublisherAttributes.h>

#include <spdlog/spdlog.h>

#include "logging/logging.h"
#include "timing/periodic.h"

namespace segway::dds {

eprosima::fastrtps::Duration_t duration_ns(std::int64_t ns) {
  return eprosima::fastrtps::Duration_t(static_cast<std::int32_t>(ns / 1000000000),
                                        static_cast<std::uint32_t>(ns % 1000000000));
}

namespace {
/// Counts a miss; true when its event is worth posting (first few of an episode, then 1 in 100).
/// `episode` is the miss's place in its episode: a reader of the events can tell the first miss
/// of an episode (1) from a thinned later one.
bool count_miss(EndpointCounters& k, std::uint32_t& total, std::uint32_t& episode) noexcept {
  total = k.deadline_missed.fetch_add(1) + 1;
  const std::int64_t now = timing::monotonic_ns();
  const std::int64_t last = k.last_miss_ns.exchange(now);
  episode = now - last > 50000000 ? (k.episode_misses.store(1), 1U) : k.episode_misses.fetch_add(1) + 1;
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
  std::uint32_t n = 0, episode = 0;
  if (count_miss(counters, n, episode))
    emit("deadline_missed", R"("side":"writer","count":%u,"episode":%u)", n, episode);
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
  std::uint32_t n = 0, episode = 0;
  if (count_miss(counters, n, episode))
    emit("deadline_missed", R"("side":"reader","count":%u,"episode":%u)", n, episode);
}
void CountingReaderListener::on_liveliness_changed(fdds::DataReader*, const fdds::LivelinessChangedStatus& s) {
  counters.liveliness_changes.fetch_add(1);
  emit("liveliness_changed", R"("side":"reader","alive":%d,"not_alive":%d)", s.alive_count, s.not_alive_count);
}
void CountingReaderListener::on_requested_incompatible_qos(fdds::DataReader*,
                                                           const fdds::RequestedIncompatibleQosStatus& s) {
  emit("incompatible_qos", R"("side":"reader","policy_id":%u)", static_cast<unsigned>(s.last_policy_id));
}

Participant::Participant(int domain, std::string family, const std::string& name, const Network& net,
                         QosOverrides overrides)
    : family_(std::move(family)), overrides_(std::move(overrides)) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos pqos;
  try {
    pqos = participant_qos(family_, net);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
  pqos.name(name);
  if (overrides_.participant) overrides_.participant(pqos);
  if (!net.discovery_server.empty()) spdlog::info("DDS discovery: client of the discovery server(s) {}", net.discovery_server);
  if (!net.address.empty() || !net.peers.empty()) {
    std::string peers;
    for (const auto& p : net.peers) peers += (peers.empty() ? "" : ", ") + p;
    spdlog::info("DDS profile '{}' on address {}, initial peers [{}]", family_,
                 net.address.empty() ? "(the profile's)" : net.address, peers.empty() ? "the profile's" : peers);
  }
  participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(domain), pqos);
  if (!participant_ && !net.security_pki.empty())
    throw SecurityRefused("dds.security.pki: Fast DDS refused the secured participant of identity '" +
                          net.security_identity + "' in '" + net.security_pki +
                          "' (its documents verified; Fast DDS 2.9.1 gives no reason: a permissions grant for another "
                          "subject or domain, or a key that does not match the certificate)");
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
  if (overrides_.writer) overrides_.writer(q);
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
  if (overrides_.reader) overrides_.reader(q);
  fdds::DataReader* r = subscriber_->create_datareader(topic, q, listener, mask);
  if (!r) throw std::runtime_error("cannot create the reader of '" + topic->get_name() + "' with profile '" + profile + "'");
  return r;
}

}  // namespace segway::dds
