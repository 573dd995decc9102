// The motor-board codec: CRC, COBS, packets, the streaming decoder.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "hardware/protocol.h"

namespace segway::hw {
namespace {

std::vector<std::uint8_t> cobs(const std::vector<std::uint8_t>& in) {
  std::vector<std::uint8_t> out(cobs_max_encoded(in.size()));
  const std::size_t n = cobs_encode(in.data(), in.size(), out.data(), out.size());
  EXPECT_GT(n, 0u);
  out.resize(n);
  return out;
}

std::vector<std::uint8_t> uncobs(const std::vector<std::uint8_t>& in) {
  std::vector<std::uint8_t> out(in.size() + 1);
  const auto n = cobs_decode(in.data(), in.size(), out.data(), out.size());
  EXPECT_TRUE(n.has_value());
  out.resize(n.value_or(0));
  return out;
}

std::vector<std::uint8_t> wire(const Message& m, std::uint16_t seq) {
  std::vector<std::uint8_t> out(kMaxFrame);
  const std::size_t n = encode(m, seq, out.data(), out.size());
  EXPECT_GT(n, 0u);
  out.resize(n);
  return out;
}

SensorFrame sample_sensor() {
  return {.board_time_us = 0x12345678, .wheel_counts = -123456, .joint_counts = 0,  // zeros in the payload exercise COBS
          .imu_angle_urad = 221657, .imu_rate_urad_s = -1000000, .imu_time_us = 0x12345600, .supply_mv = 24000,
          .applied_mv = -12345, .status = kStatusMotorEnabled};
}

TEST(HwCrc, CheckValueOf123456789) {
  const char* s = "123456789";
  EXPECT_EQ(crc16_ccitt_false(reinterpret_cast<const std::uint8_t*>(s), 9), 0x29B1);
  EXPECT_EQ(crc16_ccitt_false(nullptr, 0), 0xFFFF);  // init, no xor-out
}

TEST(HwCobs, KnownVectors) {
  // The vectors of the COBS paper / Wikipedia.
  EXPECT_EQ(cobs({}), (std::vector<std::uint8_t>{0x01}));
  EXPECT_EQ(cobs({0x00}), (std::vector<std::uint8_t>{0x01, 0x01}));
  EXPECT_EQ(cobs({0x00, 0x00}), (std::vector<std::uint8_t>{0x01, 0x01, 0x01}));
  EXPECT_EQ(cobs({0x00, 0x11, 0x00}), (std::vector<std::uint8_t>{0x01, 0x02, 0x11, 0x01}));
  EXPECT_EQ(cobs({0x11, 0x22, 0x00, 0x33}), (std::vector<std::uint8_t>{0x03, 0x11, 0x22, 0x02, 0x33}));
  EXPECT_EQ(cobs({0x11, 0x22, 0x33, 0x44}), (std::vector<std::uint8_t>{0x05, 0x11, 0x22, 0x33, 0x44}));
  EXPECT_EQ(cobs({0x11, 0x00, 0x00, 0x00}), (std::vector<std::uint8_t>{0x02, 0x11, 0x01, 0x01, 0x01}));
}

TEST(HwCobs, FullBlocksOf254) {
  std::vector<std::uint8_t> b254(254);
  for (int i = 0; i < 254; ++i) b254[i] = static_cast<std::uint8_t>(i + 1);  // 01..FE
  auto e = cobs(b254);
  ASSERT_EQ(e.size(), 255u);  // FF 01..FE, no empty block after it
  EXPECT_EQ(e[0], 0xFF);
  EXPECT_EQ(uncobs(e), b254);

  std::vector<std::uint8_t> b255 = b254;
  b255.push_back(0xFF);  // 01..FF
  e = cobs(b255);
  ASSERT_EQ(e.size(), 257u);  // FF 01..FE 02 FF
  EXPECT_EQ(e[0], 0xFF);
  EXPECT_EQ(e[255], 0x02);
  EXPECT_EQ(e[256], 0xFF);
  EXPECT_EQ(uncobs(e), b255);

  std::vector<std::uint8_t> z = {0x00};
  z.insert(z.end(), b254.begin(), b254.end());  // 00 01..FE → 01 FF 01..FE
  e = cobs(z);
  ASSERT_EQ(e.size(), 256u);
  EXPECT_EQ(e[0], 0x01);
  EXPECT_EQ(e[1], 0xFF);
  EXPECT_EQ(uncobs(e), z);
}

TEST(HwCobs, RoundTripsRunsOfZerosAndNeverEmitsZero) {
  for (std::size_t n : {0u, 1u, 2u, 5u, 63u, 64u, 253u, 254u, 255u, 508u, 600u}) {
    for (int pattern = 0; pattern < 3; ++pattern) {
      std::vector<std::uint8_t> in(n);
      for (std::size_t i = 0; i < n; ++i)
        in[i] = pattern == 0 ? 0 : pattern == 1 ? static_cast<std::uint8_t>(i % 7 == 0 ? 0 : i) : 0xAA;
      const auto e = cobs(in);
      EXPECT_LE(e.size(), cobs_max_encoded(n));
      for (auto b : e) ASSERT_NE(b, 0) << "n=" << n;
      EXPECT_EQ(uncobs(e), in) << "n=" << n << " pattern=" << pattern;
    }
  }
}

TEST(HwCobs, RefusesBadBlocks) {
  std::uint8_t out[16];
  const std::uint8_t zero_inside[] = {0x03, 0x11, 0x00};
  EXPECT_FALSE(cobs_decode(zero_inside, 3, out, sizeof out));
  const std::uint8_t runs_past_end[] = {0x05, 0x11, 0x22};
  EXPECT_FALSE(cobs_decode(runs_past_end, 3, out, sizeof out));
  const std::uint8_t code_zero[] = {0x00};
  EXPECT_FALSE(cobs_decode(code_zero, 1, out, sizeof out));
  const std::uint8_t fine[] = {0x03, 0x11, 0x22, 0x02, 0x33};
  EXPECT_FALSE(cobs_decode(fine, 5, out, 3));  // does not fit
  EXPECT_EQ(cobs_decode(fine, 5, out, 4), 4u);
}

TEST(HwPacket, LayoutIsLittleEndianWithCrcOverHeaderAndPayload) {
  Command c{.voltage_mv = -2, .flags = kCommandEnable, .sensor_seq = 0x0102};
  std::uint8_t p[kMaxPacket];
  const std::size_t n = serialize(c, 0xA1B2, p, sizeof p);
  ASSERT_EQ(n, Command::kPayload + kPacketOverhead);
  const std::uint8_t expect[] = {0x02, 0xB2, 0xA1, 0xFE, 0xFF, 0x01, 0x02, 0x01};
  EXPECT_EQ(std::memcmp(p, expect, sizeof expect), 0);
  const std::uint16_t crc = crc16_ccitt_false(p, n - 2);
  EXPECT_EQ(p[n - 2], crc & 0xFF);
  EXPECT_EQ(p[n - 1], crc >> 8);
}

TEST(HwPacket, EveryMessageRoundTrips) {
  const Message msgs[] = {
      Hello{.protocol_version = 1, .period_us = 1000, .watchdog_ms = 20},
      HelloAck{.protocol_version = 1, .period_us = 1000, .wheel_counts_per_rev = 8192,
               .joint_counts_per_rev = 16384, .max_voltage_mv = 24000},
      Command{.voltage_mv = -24000, .flags = 1, .sensor_seq = 65535},
      sample_sensor(),
      Fault{.code = 1, .board_time_us = 0xFFFFFFFF},
      Heartbeat{.host_time_us = 7},
      HeartbeatAck{.host_time_us = 7, .board_time_us = 0x80000000},
  };
  FrameDecoder d;
  std::uint16_t seq = 65530;  // wraps inside the loop
  for (const auto& m : msgs) {
    const auto w = wire(m, seq);
    EXPECT_LE(w.size(), kMaxFrame);
    EXPECT_EQ(w.back(), 0x00);
    for (std::size_t i = 0; i + 1 < w.size(); ++i) ASSERT_NE(w[i], 0x00);
    std::optional<Packet> got;
    for (auto b : w) {
      auto p = d.push(b);
      if (p) got = p;
    }
    ASSERT_TRUE(got);
    EXPECT_EQ(got->seq, seq);
    EXPECT_EQ(got->msg, m);
    EXPECT_EQ(got->msg.index(), m.index());
    ++seq;
  }
  EXPECT_EQ(d.counters().packets_ok, 7u);
  EXPECT_EQ(d.counters().lost, 0u);
  EXPECT_EQ(d.counters().crc_errors + d.counters().framing_errors, 0u);
}

TEST(HwPacket, SensorFrameFitsTheBaudBudget) {
  // 1 + 2 + 29 + 2 = 34 bytes, COBS +1, delimiter +1: 36 bytes = 360 bits at 10 bits a byte.
  EXPECT_EQ(wire(sample_sensor(), 1).size(), 36u);
}

TEST(HwDecoder, EverySingleBitFlipIsRejected) {
  const auto good = wire(sample_sensor(), 42);
  for (std::size_t i = 0; i + 1 < good.size(); ++i) {  // every byte but the delimiter
    for (int bit = 0; bit < 8; ++bit) {
      auto bad = good;
      bad[i] ^= static_cast<std::uint8_t>(1u << bit);
      FrameDecoder d;
      std::size_t n = d.feed(bad.data(), bad.size(), [](const Packet&) {});
      EXPECT_EQ(n, 0u) << "byte " << i << " bit " << bit;
      EXPECT_EQ(d.counters().packets_ok, 0u);
      EXPECT_GE(d.counters().crc_errors + d.counters().framing_errors, 1u);
      // ... and the next good frame is decoded (resynchronised on the delimiter).
      n = d.feed(good.data(), good.size(), [](const Packet&) {});
      EXPECT_EQ(n, 1u) << "byte " << i << " bit " << bit;
    }
  }
}

TEST(HwDecoder, CorruptionAfterTheCrcIsACrcError) {
  // What the emulator's --corrupt-rate does: a byte of the packet changed after its CRC.
  std::uint8_t p[kMaxPacket], w[kMaxFrame];
  const std::size_t n = serialize(sample_sensor(), 3, p, sizeof p);
  for (std::size_t i = 0; i < n; ++i) {
    for (int x = 1; x < 256; x += 37) {
      std::uint8_t q[kMaxPacket];
      std::memcpy(q, p, n);
      q[i] ^= static_cast<std::uint8_t>(x);
      const std::size_t k = frame_packet(q, n, w, sizeof w);
      FrameDecoder d;
      EXPECT_EQ(d.feed(w, k, [](const Packet&) {}), 0u);
      EXPECT_EQ(d.counters().crc_errors, 1u) << "byte " << i;
      EXPECT_EQ(d.counters().framing_errors, 0u);
    }
  }
}

TEST(HwDecoder, GarbageThenAGoodFrame) {
  std::vector<std::uint8_t> stream = {0x13, 0x37, 0xFF, 0x02, 0x99, 0x42, 0x11};  // no delimiter yet
  const auto good = wire(Heartbeat{.host_time_us = 123}, 9);
  stream.insert(stream.end(), good.begin(), good.end());
  FrameDecoder d;
  std::vector<Packet> got;
  d.feed(stream.data(), stream.size(), [&](const Packet& p) { got.push_back(p); });
  // The garbage and the good frame share one delimiter: that one frame is lost, counted.
  EXPECT_EQ(got.size(), 0u);
  EXPECT_EQ(d.counters().crc_errors + d.counters().framing_errors, 1u);
  d.feed(good.data(), good.size(), [&](const Packet& p) { got.push_back(p); });
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(std::get<Heartbeat>(got[0].msg).host_time_us, 123u);
  EXPECT_EQ(d.counters().bytes, stream.size() + good.size());

  // Garbage that ends in a delimiter is one error, the frame after it decodes.
  FrameDecoder d2;
  std::vector<std::uint8_t> s2 = {0x55, 0x66, 0x00, 0x00};
  s2.insert(s2.end(), good.begin(), good.end());
  EXPECT_EQ(d2.feed(s2.data(), s2.size(), [](const Packet&) {}), 1u);
  EXPECT_EQ(d2.counters().framing_errors + d2.counters().crc_errors, 1u);
}

TEST(HwDecoder, WrongLengthUnknownTypeAndOversizeAreFramingErrors) {
  std::uint8_t p[kMaxPacket], w[kMaxFrame + 8];
  // A HEARTBEAT with one byte too many, CRC correct.
  p[0] = static_cast<std::uint8_t>(MsgType::kHeartbeat);
  p[1] = 1;
  p[2] = 0;
  for (int i = 0; i < 5; ++i) p[3 + i] = static_cast<std::uint8_t>(i + 1);
  std::uint16_t crc = crc16_ccitt_false(p, 8);
  p[8] = static_cast<std::uint8_t>(crc & 0xFF);
  p[9] = static_cast<std::uint8_t>(crc >> 8);
  ParseError e = ParseError::kNone;
  EXPECT_FALSE(parse_packet(p, 10, &e));
  EXPECT_EQ(e, ParseError::kWrongLength);
  FrameDecoder d;
  std::size_t k = frame_packet(p, 10, w, sizeof w);
  EXPECT_EQ(d.feed(w, k, [](const Packet&) {}), 0u);
  EXPECT_EQ(d.counters().framing_errors, 1u);

  // An unknown type.
  p[0] = 0x55;
  crc = crc16_ccitt_false(p, 8);
  p[8] = static_cast<std::uint8_t>(crc & 0xFF);
  p[9] = static_cast<std::uint8_t>(crc >> 8);
  EXPECT_FALSE(parse_packet(p, 10, &e));
  EXPECT_EQ(e, ParseError::kUnknownType);
  k = frame_packet(p, 10, w, sizeof w);
  d.feed(w, k, [](const Packet&) {});
  EXPECT_EQ(d.counters().framing_errors, 2u);

  // Too short.
  EXPECT_FALSE(parse_packet(p, 4, &e));
  EXPECT_EQ(e, ParseError::kTooShort);

  // Oversize: 200 non-zero bytes, then a delimiter; one error, and the decoder recovers.
  std::vector<std::uint8_t> big(200, 0x42);
  big.push_back(0);
  d.feed(big.data(), big.size(), [](const Packet&) {});
  EXPECT_EQ(d.counters().framing_errors, 3u);
  const auto good = wire(Fault{.code = 2, .board_time_us = 5}, 0);
  EXPECT_EQ(d.feed(good.data(), good.size(), [](const Packet&) {}), 1u);
  EXPECT_EQ(d.counters().crc_errors, 0u);
}

TEST(HwDecoder, SeqGapsCountAsLost) {
  FrameDecoder d;
  auto send = [&](std::uint16_t seq) {
    const auto w = wire(Heartbeat{.host_time_us = seq}, seq);
    return d.feed(w.data(), w.size(), [](const Packet&) {});
  };
  send(10);
  send(11);
  EXPECT_EQ(d.counters().lost, 0u);
  send(14);  // 12, 13 lost
  EXPECT_EQ(d.counters().lost, 2u);
  send(65535);  // 14 → 65535 is a jump of 65520 ≥ 2^15: a restarted sender, no loss counted
  EXPECT_EQ(d.counters().lost, 2u);
  send(1);  // 65535 → 0 → 1: one lost across the wrap
  EXPECT_EQ(d.counters().lost, 3u);
  d.reset_sequence();
  send(500);
  EXPECT_EQ(d.counters().lost, 3u);
  EXPECT_EQ(d.counters().packets_ok, 6u);
}

TEST(HwEncode, RefusesASmallBuffer) {
  std::uint8_t w[10];
  EXPECT_EQ(encode(sample_sensor(), 0, w, sizeof w), 0u);
  std::uint8_t p[10];
  EXPECT_EQ(serialize(sample_sensor(), 0, p, sizeof p), 0u);
}

}  // namespace
}  // namespace segway::hw
