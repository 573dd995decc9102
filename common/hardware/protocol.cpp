#include "hardware/protocol.h"

#include <cstring>
#include <type_traits>

namespace segway::hw {
namespace {

// Little-endian writers and readers over a byte cursor; bounds are checked by the callers
// (every payload has a fixed length).
struct Writer {
  std::uint8_t* p;
  void u8(std::uint8_t v) { *p++ = v; }
  void u16(std::uint16_t v) {
    *p++ = static_cast<std::uint8_t>(v & 0xFF);
    *p++ = static_cast<std::uint8_t>(v >> 8);
  }
  void u32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) *p++ = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF);
  }
  void i16(std::int16_t v) { u16(static_cast<std::uint16_t>(v)); }
  void i32(std::int32_t v) { u32(static_cast<std::uint32_t>(v)); }
};

struct Reader {
  const std::uint8_t* p;
  std::uint8_t u8() { return *p++; }
  std::uint16_t u16() {
    const auto v = static_cast<std::uint16_t>(p[0] | (p[1] << 8));
    p += 2;
    return v;
  }
  std::uint32_t u32() {
    const std::uint32_t v = std::uint32_t(p[0]) | (std::uint32_t(p[1]) << 8) | (std::uint32_t(p[2]) << 16) |
                            (std::uint32_t(p[3]) << 24);
    p += 4;
    return v;
  }
  std::int16_t i16() { return static_cast<std::int16_t>(u16()); }
  std::int32_t i32() { return static_cast<std::int32_t>(u32()); }
};

void write_payload(Writer& w, const Hello& m) {
  w.u16(m.protocol_version);
  w.u32(m.period_us);
  w.u16(m.watchdog_ms);
}
void write_payload(Writer& w, const HelloAck& m) {
  w.u16(m.protocol_version);
  w.u32(m.period_us);
  w.u32(m.wheel_counts_per_rev);
  w.u32(m.joint_counts_per_rev);
  w.u16(m.max_voltage_mv);
}
void write_payload(Writer& w, const Command& m) {
  w.i16(m.voltage_mv);
  w.u8(m.flags);
  w.u16(m.sensor_seq);
}
void write_payload(Writer& w, const SensorFrame& m) {
  w.u32(m.board_time_us);
  w.i32(m.wheel_counts);
  w.i32(m.joint_counts);
  w.i32(m.imu_angle_urad);
  w.i32(m.imu_rate_urad_s);
  w.u32(m.imu_time_us);
  w.u16(m.supply_mv);
  w.i16(m.applied_mv);
  w.u8(m.status);
}
void write_payload(Writer& w, const Fault& m) {
  w.u8(m.code);
  w.u32(m.board_time_us);
}
void write_payload(Writer& w, const Heartbeat& m) { w.u32(m.host_time_us); }
void write_payload(Writer& w, const HeartbeatAck& m) {
  w.u32(m.host_time_us);
  w.u32(m.board_time_us);
}

void read_payload(Reader& r, Hello& m) {
  m.protocol_version = r.u16();
  m.period_us = r.u32();
  m.watchdog_ms = r.u16();
}
void read_payload(Reader& r, HelloAck& m) {
  m.protocol_version = r.u16();
  m.period_us = r.u32();
  m.wheel_counts_per_rev = r.u32();
  m.joint_counts_per_rev = r.u32();
  m.max_voltage_mv = r.u16();
}
void read_payload(Reader& r, Command& m) {
  m.voltage_mv = r.i16();
  m.flags = r.u8();
  m.sensor_seq = r.u16();
}
void read_payload(Reader& r, SensorFrame& m) {
  m.board_time_us = r.u32();
  m.wheel_counts = r.i32();
  m.joint_counts = r.i32();
  m.imu_angle_urad = r.i32();
  m.imu_rate_urad_s = r.i32();
  m.imu_time_us = r.u32();
  m.supply_mv = r.u16();
  m.applied_mv = r.i16();
  m.status = r.u8();
}
void read_payload(Reader& r, Fault& m) {
  m.code = r.u8();
  m.board_time_us = r.u32();
}
void read_payload(Reader& r, Heartbeat& m) { m.host_time_us = r.u32(); }
void read_payload(Reader& r, HeartbeatAck& m) {
  m.host_time_us = r.u32();
  m.board_time_us = r.u32();
}

template <class M>
Message parse_as(const std::uint8_t* payload) {
  M m;
  Reader r{payload};
  read_payload(r, m);
  return m;
}

}  // namespace

std::optional<std::size_t> payload_length(std::uint8_t type) {
  switch (static_cast<MsgType>(type)) {
    case MsgType::kHello: return Hello::kPayload;
    case MsgType::kHelloAck: return HelloAck::kPayload;
    case MsgType::kCommand: return Command::kPayload;
    case MsgType::kSensor: return SensorFrame::kPayload;
    case MsgType::kFault: return Fault::kPayload;
    case MsgType::kHeartbeat: return Heartbeat::kPayload;
    case MsgType::kHeartbeatAck: return HeartbeatAck::kPayload;
  }
  return std::nullopt;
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
        static_assert(n <= kMaxPacket);
        if (cap < n) return 0;
        Writer w{out};
        w.u8(static_cast<std::uint8_t>(M::kType));
        w.u16(seq);
        write_payload(w, m);
        w.u16(crc16_ccitt_false(out, n - 2));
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
  const std::uint16_t crc = static_cast<std::uint16_t>(p[n - 2] | (p[n - 1] << 8));
  if (crc16_ccitt_false(p, n - 2) != crc) return fail(ParseError::kCrc);
  const auto len = payload_length(p[0]);
  if (!len) return fail(ParseError::kUnknownType);
  if (*len + kPacketOverhead != n) return fail(ParseError::kWrongLength);
  Packet out;
  out.type = static_cast<MsgType>(p[0]);
  out.seq = static_cast<std::uint16_t>(p[1] | (p[2] << 8));
  const std::uint8_t* payload = p + 3;
  switch (out.type) {
    case MsgType::kHello: out.msg = parse_as<Hello>(payload); break;
    case MsgType::kHelloAck: out.msg = parse_as<HelloAck>(payload); break;
    case MsgType::kCommand: out.msg = parse_as<Command>(payload); break;
    case MsgType::kSensor: out.msg = parse_as<SensorFrame>(payload); break;
    case MsgType::kFault: out.msg = parse_as<Fault>(payload); break;
    case MsgType::kHeartbeat: out.msg = parse_as<Heartbeat>(payload); break;
    case MsgType::kHeartbeatAck: out.msg = parse_as<HeartbeatAck>(payload); break;
  }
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
  if (overflow || n > kMaxFrame - 1) {
    ++counters_.framing_errors;
    return std::nullopt;
  }
  std::uint8_t packet[kMaxPacket];
  const auto decoded = cobs_decode(buf_, n, packet, sizeof packet);
  if (!decoded) {
    ++counters_.framing_errors;
    return std::nullopt;
  }
  ParseError error = ParseError::kNone;
  auto p = parse_packet(packet, *decoded, &error);
  if (!p) {
    if (error == ParseError::kCrc)
      ++counters_.crc_errors;
    else
      ++counters_.framing_errors;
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
