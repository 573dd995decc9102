#include "hardware/protocol.h"

#include <tuple>
#include <type_traits>
#include <utility>

namespace segway::hw {
namespace {

// Little-endian put and get over a byte cursor; bounds are checked by the callers (every
// payload has a fixed length).
template <class T>
void put(std::uint8_t*& p, T v) {
  const auto u = static_cast<std::make_unsigned_t<T>>(v);
  for (std::size_t i = 0; i < sizeof(T); ++i) *p++ = static_cast<std::uint8_t>(u >> (8 * i));
}
template <class T>
T get(const std::uint8_t*& p) {
  using U = std::make_unsigned_t<T>;
  U u = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) u = static_cast<U>(u | (U(*p++) << (8 * i)));
  return static_cast<T>(u);
}

// Each message's fields in wire order.
constexpr auto fields(const Hello&) { return std::tuple{&Hello::protocol_version, &Hello::period_us, &Hello::watchdog_ms}; }
constexpr auto fields(const HelloAck&) {
  return std::tuple{&HelloAck::protocol_version, &HelloAck::period_us, &HelloAck::wheel_counts_per_rev,
                    &HelloAck::joint_counts_per_rev, &HelloAck::max_voltage_mv};
}
constexpr auto fields(const Command&) { return std::tuple{&Command::voltage_mv, &Command::flags, &Command::sensor_seq}; }
constexpr auto fields(const SensorFrame&) {
  return std::tuple{&SensorFrame::board_time_us,  &SensorFrame::wheel_counts,    &SensorFrame::joint_counts,
                    &SensorFrame::imu_angle_urad, &SensorFrame::imu_rate_urad_s, &SensorFrame::imu_time_us,
                    &SensorFrame::supply_mv,      &SensorFrame::applied_mv,      &SensorFrame::status};
}
constexpr auto fields(const Fault&) { return std::tuple{&Fault::code, &Fault::board_time_us}; }
constexpr auto fields(const Heartbeat&) { return std::tuple{&Heartbeat::host_time_us}; }
constexpr auto fields(const HeartbeatAck&) { return std::tuple{&HeartbeatAck::host_time_us, &HeartbeatAck::board_time_us}; }

// The comma folds run left to right: the fields go in wire order.
template <class M>
void write_payload(std::uint8_t*& p, const M& m) {
  std::apply([&](auto... f) { (put(p, m.*f), ...); }, fields(m));
}
template <class M>
void read_payload(const std::uint8_t* p, M& m) {
  std::apply([&](auto... f) { ((m.*f = get<std::remove_cvref_t<decltype(m.*f)>>(p)), ...); }, fields(m));
}
template <class M>
constexpr std::size_t wire_size() {
  return std::apply([](auto... f) { return (sizeof(M{}.*f) + ...); }, fields(M{}));
}

// Calls f(M{}) for the alternative M of Message whose type byte is `type`; false when none is.
template <class F>
bool with_type(std::uint8_t type, F&& f) {
  return [&]<std::size_t... I>(std::index_sequence<I...>) {
    return ((static_cast<std::uint8_t>(std::variant_alternative_t<I, Message>::kType) == type &&
             (f(std::variant_alternative_t<I, Message>{}), true)) ||
            ...);
  }(std::make_index_sequence<std::variant_size_v<Message>>{});
}

}  // namespace

std::optional<std::size_t> payload_length(std::uint8_t type) {
  std::optional<std::size_t> len;
  with_type(type, [&](const auto& m) { len = std::decay_t<decltype(m)>::kPayload; });
  return len;
}

std::uint16_t crc16_ccitt_false(const std::uint8_t* data, std::size_t n) {
  std::uint16_t crc = 0xFFFF;
  for (std::size_t i = 0; i < n; ++i) {
    crc = static_cast<std::uint16_t>(crc ^ (std::uint16_t(data[i]) << 8));
    for (int b = 0; b < 8; ++b)
      crc = (crc & 0x8000) ? static_cast<std::uint16_t>((crc << 1) ^ 0x1021) : static_cast<std::uint16_t>(crc << 1);
  }
  return crc;
}

std::size_t cobs_encode(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t cap) {
  if (cap < cobs_max_encoded(n)) return 0;
  std::size_t code_at = 0;  // where the current block's code byte goes
  std::size_t o = 1;
  std::uint8_t code = 1;
  for (std::size_t i = 0; i < n; ++i) {
    if (in[i] == 0) {
      out[code_at] = code;
      code_at = o++;
      code = 1;
    } else {
      out[o++] = in[i];
      if (++code == 0xFF) {  // a full block of 254 data bytes: no implied zero after it
        out[code_at] = code;
        if (i + 1 == n) return o;  // the input ends with the block: no empty block after it
        code_at = o++;
        code = 1;
      }
    }
  }
  out[code_at] = code;
  return o;
}

std::optional<std::size_t> cobs_decode(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t cap) {
  std::size_t i = 0, o = 0;
  while (i < n) {
    const std::uint8_t code = in[i++];
    if (code == 0) return std::nullopt;
    const std::size_t run = code - 1u;
    if (i + run > n) return std::nullopt;
    for (std::size_t k = 0; k < run; ++k) {
      if (in[i] == 0 || o >= cap) return std::nullopt;
      out[o++] = in[i++];
    }
    if (code != 0xFF && i < n) {  // the implied zero, except after the last block
      if (o >= cap) return std::nullopt;
      out[o++] = 0;
    }
  }
  return o;
}

std::size_t serialize(const Message& msg, std::uint16_t seq, std::uint8_t* out, std::size_t cap) {
  return std::visit(
      [&](const auto& m) -> std::size_t {
        using M = std::decay_t<decltype(m)>;
        constexpr std::size_t n = M::kPayload + kPacketOverhead;
        static_assert(n <= kMaxPacket && wire_size<M>() == M::kPayload);
        if (cap < n) return 0;
        std::uint8_t* w = out;
        put(w, static_cast<std::uint8_t>(M::kType));
        put(w, seq);
        write_payload(w, m);
        put(w, crc16_ccitt_false(out, n - 2));
        return n;
      },
      msg);
}

std::size_t frame_packet(const std::uint8_t* packet, std::size_t n, std::uint8_t* out, std::size_t cap) {
  if (cap < cobs_max_encoded(n) + 1) return 0;
  const std::size_t k = cobs_encode(packet, n, out, cap - 1);
  out[k] = 0x00;
  return k + 1;
}

std::size_t encode(const Message& msg, std::uint16_t seq, std::uint8_t* out, std::size_t cap) {
  std::uint8_t packet[kMaxPacket];
  const std::size_t n = serialize(msg, seq, packet, sizeof packet);
  return n == 0 ? 0 : frame_packet(packet, n, out, cap);
}

std::optional<Packet> parse_packet(const std::uint8_t* p, std::size_t n, ParseError* error) {
  auto fail = [&](ParseError e) -> std::optional<Packet> {
    if (error) *error = e;
    return std::nullopt;
  };
  if (n < kPacketOverhead) return fail(ParseError::kTooShort);
  const std::uint8_t* at = p + n - 2;
  if (crc16_ccitt_false(p, n - 2) != get<std::uint16_t>(at)) return fail(ParseError::kCrc);
  const auto len = payload_length(p[0]);
  if (!len) return fail(ParseError::kUnknownType);
  if (*len + kPacketOverhead != n) return fail(ParseError::kWrongLength);
  Packet out;
  out.type = static_cast<MsgType>(p[0]);
  at = p + 1;
  out.seq = get<std::uint16_t>(at);
  with_type(p[0], [&](auto m) {
    read_payload(p + 3, m);
    out.msg = m;
  });
  if (error) *error = ParseError::kNone;
  return out;
}

std::optional<Packet> FrameDecoder::push(std::uint8_t byte) {
  ++counters_.bytes;
  if (byte != 0x00) {
    if (len_ < sizeof buf_) {
      buf_[len_++] = byte;
    } else {
      overflow_ = true;  // discarded up to the next delimiter, counted once there
    }
    return std::nullopt;
  }
  return finish_frame();
}

std::optional<Packet> FrameDecoder::finish_frame() {
  const std::size_t n = len_;
  const bool overflow = overflow_;
  len_ = 0;
  overflow_ = false;
  if (n == 0 && !overflow) return std::nullopt;  // back-to-back delimiters: idle line, no error
  // The longest valid COBS block is cobs_max_encoded(kMaxPacket) = kMaxFrame − 1 bytes.
  std::uint8_t packet[kMaxPacket];
  const auto decoded = overflow || n > kMaxFrame - 1 ? std::nullopt : cobs_decode(buf_, n, packet, sizeof packet);
  if (!decoded) {
    ++counters_.framing_errors;
    return std::nullopt;
  }
  ParseError error = ParseError::kNone;
  auto p = parse_packet(packet, *decoded, &error);
  if (!p) {
    ++(error == ParseError::kCrc ? counters_.crc_errors : counters_.framing_errors);
    return std::nullopt;
  }
  if (have_seq_) {
    const auto gap = static_cast<std::uint16_t>(p->seq - static_cast<std::uint16_t>(last_seq_ + 1));
    if (gap < 0x8000) counters_.lost += gap;
  }
  have_seq_ = true;
  last_seq_ = p->seq;
  ++counters_.packets_ok;
  return p;
}

}  // namespace segway::hw
