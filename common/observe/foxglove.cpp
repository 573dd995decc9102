#include "observe/foxglove.h"

#include <limits>

#include <nlohmann/json.hpp>

namespace segway::observe {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

void put_le(std::uint8_t* out, std::uint64_t v, int bytes) noexcept {
  for (int i = 0; i < bytes; ++i) out[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

/// A JSON number that is an integer in [0, 2^32): the protocol's ids.
bool as_u32(const nlohmann::json& v, std::uint32_t& out) {
  if (!v.is_number_integer() || (!v.is_number_unsigned() && v.get<std::int64_t>() < 0)) return false;
  const auto u = v.get<std::uint64_t>();  // >= 0 here
  if (u > std::numeric_limits<std::uint32_t>::max()) return false;
  out = static_cast<std::uint32_t>(u);
  return true;
}

Refused malformed(std::string why) { return {Refused::Kind::kMalformed, std::move(why)}; }

}  // namespace

std::string choose_subprotocol(std::string_view offered) {
  while (!offered.empty()) {
    const std::size_t comma = offered.find(',');
    const std::string_view name = trim(offered.substr(0, comma));
    if (name == kSubprotocolV1 || name == kSubprotocolSdk) return std::string(name);
    if (comma == std::string_view::npos) break;
    offered.remove_prefix(comma + 1);
  }
  return {};
}

std::string server_info_json(std::string_view name, std::string_view session_id,
                             const std::map<std::string, std::string>& metadata) {
  nlohmann::json j = {{"op", "serverInfo"},
                      {"name", name},
                      {"capabilities", nlohmann::json::array({"time"})},
                      {"supportedEncodings", nlohmann::json::array()},
                      {"metadata", metadata},
                      {"sessionId", session_id}};
  return j.dump();
}

std::string advertise_json(const std::vector<ChannelInfo>& channels) {
  nlohmann::json list = nlohmann::json::array();
  for (const ChannelInfo& c : channels)
    list.push_back({{"id", c.id},
                    {"topic", c.topic},
                    {"encoding", "cdr"},
                    {"schemaName", c.schema_name},
                    {"schema", c.schema},
                    {"schemaEncoding", "omgidl"}});
  return nlohmann::json{{"op", "advertise"}, {"channels", list}}.dump();
}

std::string status_json(StatusLevel level, std::string_view message) {
  return nlohmann::json{{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}}.dump();
}

ClientOp parse_client_op(std::string_view text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return malformed("not JSON");
  if (!j.is_object()) return malformed("not a JSON object");
  const auto op_it = j.find("op");
  if (op_it == j.end() || !op_it->is_string()) return malformed("no \"op\" string");
  const std::string op = op_it->get<std::string>();
  if (op == "subscribe") {
    const auto subs = j.find("subscriptions");
    if (subs == j.end() || !subs->is_array()) return malformed("subscribe: no \"subscriptions\" array");
    Subscribe s;
    for (const nlohmann::json& e : *subs) {
      std::uint32_t id = 0, channel = 0;
      if (!e.is_object() || !e.contains("id") || !e.contains("channelId") || !as_u32(e["id"], id) ||
          !as_u32(e["channelId"], channel))
        return malformed("subscribe: each subscription needs integer \"id\" and \"channelId\" in [0, 2^32)");
      s.subscriptions.emplace_back(id, channel);
    }
    return s;
  }
  if (op == "unsubscribe") {
    const auto ids = j.find("subscriptionIds");
    if (ids == j.end() || !ids->is_array()) return malformed("unsubscribe: no \"subscriptionIds\" array");
    Unsubscribe u;
    for (const nlohmann::json& e : *ids) {
      std::uint32_t id = 0;
      if (!as_u32(e, id)) return malformed("unsubscribe: subscription ids are integers in [0, 2^32)");
      u.subscription_ids.push_back(id);
    }
    return u;
  }
  // The protocol's other client operations: this server is read-only (no client publishing,
  // parameters, services, connection graph or assets), and says so.
  static constexpr std::string_view kProtocolOps[] = {
      "advertise",           "unadvertise",       "getParameters", "setParameters",
      "subscribeParameterUpdates", "unsubscribeParameterUpdates", "callService",
      "subscribeConnectionGraph", "unsubscribeConnectionGraph", "fetchAsset"};
  for (std::string_view known : kProtocolOps)
    if (op == known) return Refused{Refused::Kind::kUnsupported, "\"" + op + "\" is not offered: this server is read-only"};
  return Refused{Refused::Kind::kUnknownOp, "unknown op \"" + op.substr(0, 64) + "\""};
}

void message_data_header(std::uint8_t (&out)[kMessageHeaderSize], std::uint32_t subscription_id,
                         std::uint64_t receive_time_ns) noexcept {
  out[0] = kOpMessageData;
  put_le(out + 1, subscription_id, 4);
  put_le(out + 5, receive_time_ns, 8);
}

void time_frame(std::uint8_t (&out)[kTimeFrameSize], std::uint64_t time_ns) noexcept {
  out[0] = kOpTime;
  put_le(out + 1, time_ns, 8);
}

}  // namespace segway::observe
