// The Foxglove protocol's messages and frames (common/observe), without a socket.
#include <cstring>
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "observe/foxglove.h"
#include "observe/schema.h"

using namespace segway::observe;

TEST(Foxglove, EitherSubprotocolIsAcceptedAndTheOneOfferedIsEchoed) {
  EXPECT_EQ(choose_subprotocol("foxglove.websocket.v1"), "foxglove.websocket.v1");
  EXPECT_EQ(choose_subprotocol("foxglove.sdk.v1"), "foxglove.sdk.v1");
  EXPECT_EQ(choose_subprotocol("chat, foxglove.sdk.v1 ,foxglove.websocket.v1"), "foxglove.sdk.v1");
  EXPECT_EQ(choose_subprotocol("foxglove.websocket.v2"), "");
  EXPECT_EQ(choose_subprotocol(""), "");
  EXPECT_EQ(choose_subprotocol(" , ,"), "");
}

TEST(Foxglove, ServerInfoHasTheTimeCapabilityAndTheMetadata) {
  const auto j = nlohmann::json::parse(server_info_json("segway-bridge", "42", {{"wheel_radius_m", "0.2"}}));
  EXPECT_EQ(j["op"], "serverInfo");
  EXPECT_EQ(j["name"], "segway-bridge");
  EXPECT_EQ(j["capabilities"], nlohmann::json::array({"time"}));
  EXPECT_EQ(j["metadata"]["wheel_radius_m"], "0.2");
  EXPECT_EQ(j["sessionId"], "42");
}

TEST(Foxglove, ChannelsAreAdvertisedAsCdrAgainstTheOmgIdlSchema) {
  const auto j = nlohmann::json::parse(
      advertise_json({{1, "segway/state", std::string(kPlantStateSchema), std::string(segway_idl())}}));
  ASSERT_EQ(j["channels"].size(), 1u);
  const auto& c = j["channels"][0];
  EXPECT_EQ(c["id"], 1);
  EXPECT_EQ(c["topic"], "segway/state");
  EXPECT_EQ(c["encoding"], "cdr");
  EXPECT_EQ(c["schemaEncoding"], "omgidl");
  EXPECT_EQ(c["schemaName"], "segway::msg::PlantState");
  EXPECT_NE(c["schema"].get<std::string>().find("struct PlantState"), std::string::npos);
}

TEST(Foxglove, TheBuiltInIdlIsTheProjectsIdl) {
  std::ifstream f(SEGWAY_SOURCE_DIR "/idl/segway.idl");
  EXPECT_EQ(std::string(segway_idl()), std::string(std::istreambuf_iterator<char>(f), {}));
}

TEST(Foxglove, SubscribeAndUnsubscribeAreRead) {
  const ClientOp s = parse_client_op(R"({"op":"subscribe","subscriptions":[{"id":7,"channelId":1},{"id":8,"channelId":3}]})");
  ASSERT_TRUE(std::holds_alternative<Subscribe>(s));
  const auto& subs = std::get<Subscribe>(s).subscriptions;
  ASSERT_EQ(subs.size(), 2u);
  EXPECT_EQ(subs[0], std::make_pair(7u, 1u));
  EXPECT_EQ(subs[1], std::make_pair(8u, 3u));
  const ClientOp u = parse_client_op(R"({"op":"unsubscribe","subscriptionIds":[7]})");
  ASSERT_TRUE(std::holds_alternative<Unsubscribe>(u));
  EXPECT_EQ(std::get<Unsubscribe>(u).subscription_ids, std::vector<std::uint32_t>{7});
}

TEST(Foxglove, AnythingElseIsRefusedNamingWhy) {
  const auto refused = [](std::string_view text) {
    const ClientOp op = parse_client_op(text);
    EXPECT_TRUE(std::holds_alternative<Refused>(op)) << text;
    return std::holds_alternative<Refused>(op) ? std::get<Refused>(op) : Refused{Refused::Kind::kMalformed, ""};
  };
  EXPECT_EQ(refused("{not json").kind, Refused::Kind::kMalformed);
  EXPECT_EQ(refused("[1,2]").why, "not a JSON object");
  EXPECT_EQ(refused(R"({"subscriptions":[]})").why, "no \"op\" string");
  EXPECT_EQ(refused(R"({"op":"subscribe"})").kind, Refused::Kind::kMalformed);
  EXPECT_EQ(refused(R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})").kind, Refused::Kind::kMalformed);
  EXPECT_EQ(refused(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":4294967296}]})").kind,
            Refused::Kind::kMalformed);
  EXPECT_EQ(refused(R"({"op":"subscribe","subscriptions":[{"id":1.5,"channelId":1}]})").kind, Refused::Kind::kMalformed);
  EXPECT_EQ(refused(R"({"op":"unsubscribe","subscriptionIds":["a"]})").kind, Refused::Kind::kMalformed);
  const Refused unknown = refused(R"({"op":"launchMissiles"})");
  EXPECT_EQ(unknown.kind, Refused::Kind::kUnknownOp);
  EXPECT_EQ(unknown.why, "unknown op \"launchMissiles\"");
  const Refused publish = refused(R"({"op":"advertise","channels":[]})");
  EXPECT_EQ(publish.kind, Refused::Kind::kUnsupported);
  EXPECT_NE(publish.why.find("read-only"), std::string::npos);
  EXPECT_EQ(refused(R"({"op":"setParameters","parameters":[]})").kind, Refused::Kind::kUnsupported);
  // A long op name is cut in the reply.
  EXPECT_LT(refused(R"({"op":")" + std::string(10000, 'x') + R"("})").why.size(), 100u);
}

TEST(Foxglove, BinaryFramesAreLittleEndianAsTheSpecSays) {
  std::uint8_t h[kMessageHeaderSize];
  message_data_header(h, 0x01020304u, 0x1112131415161718ull);
  const std::uint8_t expect[] = {0x01, 0x04, 0x03, 0x02, 0x01, 0x18, 0x17, 0x16, 0x15, 0x14, 0x13, 0x12, 0x11};
  EXPECT_EQ(0, std::memcmp(h, expect, sizeof expect));
  std::uint8_t t[kTimeFrameSize];
  time_frame(t, 0x0102030405060708ull);
  const std::uint8_t expect_t[] = {0x02, 0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01};
  EXPECT_EQ(0, std::memcmp(t, expect_t, sizeof expect_t));
}
