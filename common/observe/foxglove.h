#pragma once
/// @file
/// The Foxglove WebSocket protocol (github.com/foxglove/ws-protocol, docs/spec.md), the parts a
/// read-only server needs: the JSON messages it sends (serverInfo, advertise, status), the
/// client operations it reads (subscribe, unsubscribe), and the binary frames (message data,
/// time). Pure: strings and bytes in and out, no sockets; the bridge's server (Boost.Beast)
/// uses it, and the unit tests check it without one.
///
/// Channels carry each topic's samples as DDS has them: `encoding: cdr` (the Fast DDS
/// serialized payload, its 4-byte encapsulation header included) against an `omgidl` schema
/// (the project's IDL text), so Foxglove, Lichtblick and the field's decoders read them as they
/// are, with nothing converted.

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace segway::observe {

/// The two names of the protocol: older clients offer the first, Lichtblick and Foxglove's
/// newer SDK the second. A server accepts either and echoes the one the client offered.
inline constexpr std::string_view kSubprotocolV1 = "foxglove.websocket.v1";
inline constexpr std::string_view kSubprotocolSdk = "foxglove.sdk.v1";

/// The subprotocol to answer for a Sec-WebSocket-Protocol header ("a, b, c"): the first
/// offered name this server speaks; empty when it offers none of them.
std::string choose_subprotocol(std::string_view offered);

/// One advertised channel: a topic of the loop with its schema.
struct ChannelInfo {
  std::uint32_t id = 0;
  std::string topic;        ///< the DDS topic name, e.g. "segway/state"
  std::string schema_name;  ///< the IDL's scoped name, e.g. "segway::msg::PlantState"
  std::string schema;       ///< the IDL text
};

/// {"op":"serverInfo"}: the server's name, capabilities ["time"], supportedEncodings [] (the
/// server accepts no client publishing), metadata, sessionId.
std::string server_info_json(std::string_view name, std::string_view session_id,
                             const std::map<std::string, std::string>& metadata);
/// {"op":"advertise","channels":[...]} with encoding "cdr" and schemaEncoding "omgidl".
std::string advertise_json(const std::vector<ChannelInfo>& channels);

enum class StatusLevel : int { kInfo = 0, kWarning = 1, kError = 2 };
/// {"op":"status","level":L,"message":M}.
std::string status_json(StatusLevel level, std::string_view message);

/// What a client asked for, read from one of its text frames.
struct Subscribe {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> subscriptions;  ///< (subscription id, channel id)
};
struct Unsubscribe {
  std::vector<std::uint32_t> subscription_ids;
};
/// A frame the server refuses, and why (its text goes back to the client in a status).
struct Refused {
  enum class Kind {
    kMalformed,    ///< not JSON, not an object, or a field of the wrong type
    kUnknownOp,    ///< an "op" the protocol does not have
    kUnsupported,  ///< an op of the protocol that this read-only server does not offer
  } kind;
  std::string why;
};
using ClientOp = std::variant<Subscribe, Unsubscribe, Refused>;

/// Parses one text frame of a client. Never throws: anything else than a well-formed subscribe
/// or unsubscribe is a Refused naming what is wrong.
ClientOp parse_client_op(std::string_view text);

/// Binary opcodes of the server (spec: "Binary messages").
inline constexpr std::uint8_t kOpMessageData = 0x01;
inline constexpr std::uint8_t kOpTime = 0x02;

/// The 13 bytes before a message's payload: opcode 0x01, subscription id (u32 LE), receive
/// timestamp [ns] (u64 LE).
inline constexpr std::size_t kMessageHeaderSize = 13;
void message_data_header(std::uint8_t (&out)[kMessageHeaderSize], std::uint32_t subscription_id,
                         std::uint64_t receive_time_ns) noexcept;
/// A whole time frame: opcode 0x02 and the server's time [ns] (u64 LE).
inline constexpr std::size_t kTimeFrameSize = 9;
void time_frame(std::uint8_t (&out)[kTimeFrameSize], std::uint64_t time_ns) noexcept;

}  // namespace segway::observe
