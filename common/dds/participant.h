#pragma once
/// @file
/// RAII ownership of the Fast DDS entities of one service, with every QoS taken from the XML
/// profiles in deploy/qos/ (transports included), and listeners that count what the loop
/// must know: deadline misses, matches, liveliness changes.

#include <atomic>
#include <functional>
#include <cstdint>
#include <string>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "dds/network.h"
#include "logging/logging.h"

namespace segway::dds {

namespace fdds = eprosima::fastdds::dds;

/// Topic names of the loop (see idl/README.md).
inline constexpr const char* kStateTopic = "segway/state";
inline constexpr const char* kCommandTopic = "segway/command";
inline constexpr const char* kSafetyTopic = "segway/safety";
inline constexpr const char* kSetpointTopic = "segway/setpoint";

/// Where the listeners report what they see; may be null. Listeners run on DDS threads,
/// the controller's on the control path, so they only post(): no allocation, no lock.
using EventSink = logging::EventLog*;

/// Counters shared by the writer and reader listeners of one endpoint. Lock-free.
struct EndpointCounters {
  std::atomic<std::uint32_t> deadline_missed{0};
  std::atomic<std::int64_t> last_miss_ns{0};       ///< for thinning the events of one episode
  std::atomic<std::uint32_t> episode_misses{0};
  std::atomic<std::int32_t> matched{0};
  std::atomic<std::uint32_t> liveliness_changes{0};
};

/// Writer listener: counts offered-deadline misses and matches and reports them. Every writer
/// with a deadline needs one (Fast DDS 2.9 dereferences it on a miss). Events of a run of
/// misses are thinned (the first 5 of each episode, then one in 100; an episode starts after
/// 50 ms without a miss); the counters count every one.
class CountingWriterListener : public fdds::DataWriterListener {
 public:
  CountingWriterListener(std::string topic, EventSink sink) : topic_(std::move(topic)), sink_(sink) {}
  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override;
  void on_offered_deadline_missed(fdds::DataWriter*, const fdds::OfferedDeadlineMissedStatus& s) override;
  void on_offered_incompatible_qos(fdds::DataWriter*, const fdds::OfferedIncompatibleQosStatus& s) override;
  void on_liveliness_lost(fdds::DataWriter*, const fdds::LivelinessLostStatus& s) override;
  /// Count misses only while `upstream` (the endpoint whose data drives this one) is matched:
  /// a controller's command writer is not late when no plant is there to answer.
  void gate_on(const EndpointCounters* upstream) { gate_ = upstream; }
  EndpointCounters counters;

 protected:
  const EndpointCounters* gate_ = nullptr;
  /// Posts {"topic": ..., <fields>}; fields is a printf format. Allocation-free.
  void emit(const char* event, const char* format, ...) const noexcept __attribute__((format(printf, 3, 4)));
  std::string topic_;
  EventSink sink_;
};

/// Reader listener: counts requested-deadline misses, matches and liveliness changes.
/// Services derive from it and override on_data_available(), calling note_sample() for each
/// valid sample. Deadline misses count only while the stream runs (after its first sample,
/// with a writer matched): Fast DDS also fires before the first sample and after the writer left.
class CountingReaderListener : public fdds::DataReaderListener {
 public:
  CountingReaderListener(std::string topic, EventSink sink) : topic_(std::move(topic)), sink_(sink) {}
  void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& s) override;
  void on_requested_deadline_missed(fdds::DataReader*, const fdds::RequestedDeadlineMissedStatus& s) override;
  void on_liveliness_changed(fdds::DataReader*, const fdds::LivelinessChangedStatus& s) override;
  void on_requested_incompatible_qos(fdds::DataReader*, const fdds::RequestedIncompatibleQosStatus& s) override;
  /// As CountingWriterListener::gate_on.
  void gate_on(const EndpointCounters* upstream) { gate_ = upstream; }
  EndpointCounters counters;
  /// Marks the stream as running; after deadline misses, reports that samples resumed.
  /// Allocation-free (it runs on the control path).
  void note_sample() noexcept;

 protected:
  std::atomic<bool> started_{false};
  const EndpointCounters* gate_ = nullptr;
  std::uint32_t misses_at_last_sample_ = 0;  // touched by the listener thread only
  /// As CountingWriterListener::emit.
  void emit(const char* event, const char* format, ...) const noexcept __attribute__((format(printf, 3, 4)));
  std::string topic_;
  EventSink sink_;
};

/// Changes to every QoS a Participant builds, applied last (after the profile and the settings
/// of the config): for the benchmark that takes the round trip apart (bench/dds_pingpong:
/// no deadline, no liveliness, another transport). The services leave them empty.
struct QosOverrides {
  std::function<void(fdds::DomainParticipantQos&)> participant;
  std::function<void(fdds::DataWriterQos&)> writer;
  std::function<void(fdds::DataReaderQos&)> reader;
};

/// One service's participant with its publisher, subscriber, topics, writers and readers.
/// QoS come from the profiles "<family>.participant" and "<family>.<endpoint>" (endpoint e.g.
/// "state.writer"); only the deadline is set here, from the control period in the config.
class Participant {
 public:
  /// @throws std::runtime_error naming the profile or entity that could not be created.
  Participant(int domain, std::string family, const std::string& name, const Network& net = {},
              QosOverrides overrides = {});
  ~Participant();
  // Owns the DomainParticipant and everything it contains; they must be deleted exactly once.
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  /// Registers the type (once) and creates the topic.
  fdds::Topic* topic(const std::string& name, fdds::TypeSupport type);

  fdds::DataWriter* writer(fdds::Topic* topic, const std::string& endpoint, fdds::DataWriterListener* listener,
                           std::int64_t deadline_ns, std::int32_t ownership_strength = -1);
  /// `mask`: the statuses the listener is called for (all by default). A reader served by a
  /// WaitSet leaves data_available out, so that its StatusCondition triggers instead.
  fdds::DataReader* reader(fdds::Topic* topic, const std::string& endpoint, fdds::DataReaderListener* listener,
                           std::int64_t deadline_ns, fdds::StatusMask mask = fdds::StatusMask::all());

  /// Deletes a writer now (its readers see it unmatched at once), e.g. at the end of a stream.
  void delete_writer(fdds::DataWriter* writer);
  /// Deletes a reader now: its listener is not called again once this returns.
  void delete_reader(fdds::DataReader* reader);

  /// false: every endpoint created from here on has data-sharing off (shared-memory or UDP
  /// transport only, as the family's participant profile says): dds.data_sharing.
  void set_data_sharing(bool on) { data_sharing_ = on; }

 private:
  std::string family_;
  QosOverrides overrides_;
  bool data_sharing_ = true;
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
};

/// Duration of Fast DDS from nanoseconds.
eprosima::fastrtps::Duration_t duration_ns(std::int64_t ns);

}  // namespace segway::dds
