#pragma once
/// @file
/// The binary serial protocol between the plant service's bridge (host) and a motor board,
/// version 1 (docs/hardware.md is the spec). Pure: no I/O, no allocation anywhere here.
///
/// Wire: each packet is COBS-encoded and followed by one 0x00 delimiter. A packet before
/// COBS is `type:u8 | seq:u16 | payload | crc:u16`, little-endian, with CRC-16/CCITT-FALSE
/// over type, seq and payload. Every type has a fixed payload length.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <variant>

namespace segway::hw {

inline constexpr std::uint16_t kProtocolVersion = 1;
/// Longest packet before COBS (type + seq + payload + crc).
inline constexpr std::size_t kMaxPacket = 64;
/// Header (type, seq) and trailer (crc) bytes around a payload.
inline constexpr std::size_t kPacketOverhead = 5;
/// COBS adds one byte per started 254-byte block (one, for packets ≤ 64 bytes).
inline constexpr std::size_t cobs_max_encoded(std::size_t n) { return n + n / 254 + 1; }
/// Longest frame on the wire: COBS of the longest packet and the 0x00 delimiter.
inline constexpr std::size_t kMaxFrame = cobs_max_encoded(kMaxPacket) + 1;

enum class MsgType : std::uint8_t {
  kHello = 0x01,
  kCommand = 0x02,
  kHeartbeat = 0x04,
  kHelloAck = 0x81,
  kSensor = 0x82,
  kFault = 0x83,
  kHeartbeatAck = 0x84,
};

/// COMMAND flags.
inline constexpr std::uint8_t kCommandEnable = 0x01;
/// SENSOR status bits.
inline constexpr std::uint8_t kStatusWatchdogTripped = 0x01;
inline constexpr std::uint8_t kStatusMotorEnabled = 0x02;
inline constexpr std::uint8_t kStatusFault = 0x04;

enum class FaultCode : std::uint8_t { kWatchdog = 1, kOvercurrent = 2, kUndervoltage = 3, kProtocol = 4 };

/// 0x01 host→board: opens (or restarts) a session.
struct Hello {
  std::uint16_t protocol_version = kProtocolVersion;
  std::uint32_t period_us = 0;    ///< sensor period asked for (0: the board's own)
  std::uint16_t watchdog_ms = 0;  ///< command watchdog (0: the board's default)
  static constexpr MsgType kType = MsgType::kHello;
  static constexpr std::size_t kPayload = 8;
  bool operator==(const Hello&) const = default;
};

/// 0x81 board→host: the board's answer to HELLO (its own version, even when it differs).
struct HelloAck {
  std::uint16_t protocol_version = kProtocolVersion;
  std::uint32_t period_us = 0;             ///< the period the board will send SENSOR at
  std::uint32_t wheel_counts_per_rev = 0;  ///< motor encoder counts per wheel revolution
  std::uint32_t joint_counts_per_rev = 0;  ///< inter-link encoder counts per revolution
  std::uint16_t max_voltage_mv = 0;        ///< the driver's limit (= supply)
  static constexpr MsgType kType = MsgType::kHelloAck;
  static constexpr std::size_t kPayload = 16;
  bool operator==(const HelloAck&) const = default;
};

/// 0x02 host→board: the voltage to apply.
struct Command {
  std::int16_t voltage_mv = 0;
  std::uint8_t flags = 0;         ///< bit0 ENABLE; ENABLE=0 is the safe state (0 V)
  std::uint16_t sensor_seq = 0;   ///< seq of the SENSOR frame this answers
  static constexpr MsgType kType = MsgType::kCommand;
  static constexpr std::size_t kPayload = 5;
  bool operator==(const Command&) const = default;
};

/// 0x82 board→host: one sample, every period.
struct SensorFrame {
  std::uint32_t board_time_us = 0;  ///< board clock when the frame was sampled
  std::int32_t wheel_counts = 0;    ///< motor encoder: φ0 − φ1, counts per wheel revolution
  std::int32_t joint_counts = 0;    ///< inter-link encoder: φ2 − φ1
  std::int32_t imu_angle_urad = 0;  ///< φ1 [µrad]
  std::int32_t imu_rate_urad_s = 0; ///< ω1 [µrad/s]
  std::uint32_t imu_time_us = 0;    ///< the IMU sample's own time stamp (board clock)
  std::uint16_t supply_mv = 0;
  std::int16_t applied_mv = 0;      ///< what the board applies now
  std::uint8_t status = 0;          ///< kStatus* bits
  static constexpr MsgType kType = MsgType::kSensor;
  static constexpr std::size_t kPayload = 29;
  bool operator==(const SensorFrame&) const = default;
};

/// 0x83 board→host.
struct Fault {
  std::uint8_t code = 0;  ///< FaultCode
  std::uint32_t board_time_us = 0;
  static constexpr MsgType kType = MsgType::kFault;
  static constexpr std::size_t kPayload = 5;
  bool operator==(const Fault&) const = default;
};

/// 0x04 host→board.
struct Heartbeat {
  std::uint32_t host_time_us = 0;
  static constexpr MsgType kType = MsgType::kHeartbeat;
  static constexpr std::size_t kPayload = 4;
  bool operator==(const Heartbeat&) const = default;
};

/// 0x84 board→host: the heartbeat echoed with the board's clock.
struct HeartbeatAck {
  std::uint32_t host_time_us = 0;  ///< echo
  std::uint32_t board_time_us = 0;
  static constexpr MsgType kType = MsgType::kHeartbeatAck;
  static constexpr std::size_t kPayload = 8;
  bool operator==(const HeartbeatAck&) const = default;
};

using Message = std::variant<Hello, HelloAck, Command, SensorFrame, Fault, Heartbeat, HeartbeatAck>;

/// A decoded packet.
struct Packet {
  MsgType type = MsgType::kHello;
  std::uint16_t seq = 0;
  Message msg;
};

/// Payload length of a type; nullopt for an unknown type.
std::optional<std::size_t> payload_length(std::uint8_t type);

/// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no xor-out ("123456789" → 0x29B1).
std::uint16_t crc16_ccitt_false(const std::uint8_t* data, std::size_t n);

/// COBS-encodes n bytes (no delimiter appended). Returns the encoded length, or 0 when cap
/// is smaller than cobs_max_encoded(n).
std::size_t cobs_encode(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t cap);

/// Decodes one COBS block (without its delimiter). nullopt on bad COBS (a zero byte, a code
/// that runs past the end) or when the output does not fit in cap.
std::optional<std::size_t> cobs_decode(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t cap);

/// The packet before COBS: type, seq, payload, crc. Returns its length, or 0 when cap is too small.
std::size_t serialize(const Message& msg, std::uint16_t seq, std::uint8_t* out, std::size_t cap);

/// COBS of a packet followed by the 0x00 delimiter. Returns the wire length, or 0 when cap is too small.
std::size_t frame_packet(const std::uint8_t* packet, std::size_t n, std::uint8_t* out, std::size_t cap);

/// serialize + frame_packet: the wire bytes including the delimiter (≤ kMaxFrame), or 0
/// when cap is too small.
std::size_t encode(const Message& msg, std::uint16_t seq, std::uint8_t* out, std::size_t cap);

/// Why a packet was refused by parse_packet.
enum class ParseError : std::uint8_t { kNone, kTooShort, kCrc, kUnknownType, kWrongLength };

/// Parses a packet before COBS (type, seq, payload, crc). The CRC is checked first, so any
/// corruption of a packet is a kCrc; an intact packet of an unknown type or of the wrong
/// length for its type is a framing error.
std::optional<Packet> parse_packet(const std::uint8_t* p, std::size_t n, ParseError* error = nullptr);

struct DecoderCounters {
  std::uint64_t packets_ok = 0;
  std::uint64_t crc_errors = 0;
  std::uint64_t framing_errors = 0;  ///< bad COBS, too short, wrong length, unknown type, oversize
  std::uint64_t lost = 0;            ///< packets missing from seq gaps
  std::uint64_t bytes = 0;           ///< every byte fed
};

/// Streaming receiver: fed bytes as they come, yields each valid packet. Resynchronises on
/// the next 0x00 after any error. Counts seq gaps of good packets as lost: a jump forward of
/// less than 2^15 adds the packets skipped; a jump back (a restarted sender) is taken as the
/// new start. Fixed buffers only.
class FrameDecoder {
 public:
  /// One byte in; a packet when it completed a valid frame.
  std::optional<Packet> push(std::uint8_t byte);

  /// Feeds n bytes, calling on_packet(const Packet&) for each valid one. Returns how many.
  template <class OnPacket>
  std::size_t feed(const std::uint8_t* data, std::size_t n, OnPacket&& on_packet) {
    std::size_t count = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (auto p = push(data[i])) {
        on_packet(*p);
        ++count;
      }
    }
    return count;
  }

  const DecoderCounters& counters() const { return counters_; }
  /// Forgets the last seq seen (the next packet starts the count afresh); counters stay.
  void reset_sequence() { have_seq_ = false; }
  /// Drops a partial frame and the last seq seen; counters stay.
  void reset() {
    len_ = 0;
    overflow_ = false;
    have_seq_ = false;
  }

 private:
  std::optional<Packet> finish_frame();

  std::uint8_t buf_[kMaxFrame] = {};
  std::size_t len_ = 0;
  bool overflow_ = false;
  bool have_seq_ = false;
  std::uint16_t last_seq_ = 0;
  DecoderCounters counters_;
};

/// Per-direction sequence counter: next() returns 0, 1, 2, … wrapping at 2^16.
class SeqCounter {
 public:
  std::uint16_t next() { return seq_++; }

 private:
  std::uint16_t seq_ = 0;
};

}  // namespace segway::hw
