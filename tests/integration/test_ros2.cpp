// ROS 2 on the wire, without ROS 2: with dds.ros2_naming the loop runs under ROS 2's names, and
// a participant that knows only those names (the topic rt/segway/state and the type
// segway::msg::dds_::PlantState_, decoded in the field order of idl/ros2/segway/msg/PlantState.msg,
// not with the project's generated code) receives the loop's states. And the bridge serves them.
#include <atomic>
#include <cmath>
#include <thread>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include "dds/participant.h"
#include "loop_fixture.h"

namespace segway::test {
namespace {

namespace fdds = eprosima::fastdds::dds;

/// What a ROS 2 node's type support for segway/msg/PlantState reads: the .msg's fields in order.
struct Ros2PlantState {
  std::uint64_t plant_epoch = 0, seq = 0;
  std::int64_t stamp_ns = 0;
  double sim_time = 0, phi[3] = {}, omega[3] = {}, applied_voltage = 0;
  std::int64_t round_trip_ns = 0;
  std::uint32_t status_flags = 0, controller_id = 0;
  std::uint64_t config_digest = 0;
};

class Ros2PlantStateType : public fdds::TopicDataType {
 public:
  Ros2PlantStateType() {
    setName("segway::msg::dds_::PlantState_");
    m_typeSize = 256;
    m_isGetKeyDefined = false;
  }
  bool serialize(void*, eprosima::fastrtps::rtps::SerializedPayload_t*) override { return false; }
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    auto& s = *static_cast<Ros2PlantState*>(data);
    eprosima::fastcdr::FastBuffer buffer(reinterpret_cast<char*>(payload->data), payload->length);
    eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
    try {
      cdr.read_encapsulation();
      cdr >> s.plant_epoch >> s.seq >> s.stamp_ns >> s.sim_time;
      for (double& v : s.phi) cdr >> v;
      for (double& v : s.omega) cdr >> v;
      cdr >> s.applied_voltage >> s.round_trip_ns >> s.status_flags >> s.controller_id >> s.config_digest;
    } catch (...) {
      return false;
    }
    return true;
  }
  std::function<std::uint32_t()> getSerializedSizeProvider(void*) override {
    return [] { return 256u; };
  }
  void* createData() override { return new Ros2PlantState(); }
  void deleteData(void* d) override { delete static_cast<Ros2PlantState*>(d); }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t*, bool) override { return false; }
};

class Counter : public fdds::DataReaderListener {
 public:
  void on_data_available(fdds::DataReader* r) override {
    Ros2PlantState s;
    fdds::SampleInfo info;
    while (r->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK)
      if (info.valid_data) {
        ++states;
        if (s.sim_time > last_time.load()) {
          last_time.store(s.sim_time);
          last_phi1.store(s.phi[1]);
        }
        max_seq.store(std::max(max_seq.load(), s.seq));
      }
  }
  std::atomic<std::uint64_t> states{0}, max_seq{0};
  std::atomic<double> last_phi1{NAN}, last_time{-1};
};

}  // namespace

TEST(Ros2, AParticipantThatKnowsOnlyTheRos2NamesReceivesTheLoopsStates) {
  const int domain = domains::kRos2;
  Loop loop("ros2_names", domain, {"dds.ros2_naming=true"});
  // A participant of this host's transports (the QoS file's participant profile: UDP on
  // loopback), with nothing of the project's types: it names the topic and the type as ROS 2 does.
  dds::load_profiles(SEGWAY_SOURCE_DIR "/deploy/qos/segway_qos.xml");
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipant* p = factory->create_participant(domain, dds::participant_qos("default"));
  ASSERT_NE(p, nullptr);
  fdds::TypeSupport type(new Ros2PlantStateType());
  ASSERT_EQ(type.register_type(p), ReturnCode_t::RETCODE_OK);
  fdds::Topic* topic = p->create_topic("rt/segway/state", "segway::msg::dds_::PlantState_", fdds::TOPIC_QOS_DEFAULT);
  ASSERT_NE(topic, nullptr);
  fdds::Subscriber* sub = p->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
  q.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  q.data_sharing().off();
  Counter counter;
  fdds::DataReader* reader = sub->create_datareader(topic, q, &counter);
  ASSERT_NE(reader, nullptr);

  ASSERT_TRUE(loop.start_running("3")) << loop.log("plant");
  EXPECT_EQ(loop.plant->wait(30), 0) << loop.log("plant");
  loop.controller->stop();
  loop.supervisor->stop();
  sub->delete_datareader(reader);
  p->delete_contained_entities();
  factory->delete_participant(p);

  // The loop itself ran under the ROS 2 names (all three services agree), and stayed up.
  const auto plant = loop.summary("plant");
  EXPECT_TRUE(plant["loop_ran"].get<bool>()) << plant;
  EXPECT_FALSE(plant["fell"].get<bool>()) << plant;
  EXPECT_GT(counter.states.load(), 1000u) << "the ROS 2-named reader received too few of the plant's states";
  EXPECT_GT(counter.max_seq.load(), 1000u);
  // The latest state decoded is the plant's own, bit for bit (the ROS 2 field order is the IDL's).
  bool found = false;
  for (const auto& r : read_csv(loop.path("telemetry.csv")))
    if (r[0] == counter.last_time.load()) {
      found = true;
      EXPECT_EQ(counter.last_phi1.load(), r[2]) << "at t = " << r[0];
    }
  EXPECT_TRUE(found) << "no telemetry row at t = " << counter.last_time.load();
}

}  // namespace segway::test
