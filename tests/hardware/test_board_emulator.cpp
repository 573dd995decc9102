// The board emulator's board without its pseudo-terminal: the same BoardEmulator that
// segway-board-sim runs, driven here byte for byte on a clock the test owns.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "board_emulator.h"
#include "config/config.h"
#include "hardware/protocol.h"
#include "logging/logging.h"

namespace segway::hw {
namespace {

constexpr std::int64_t kMs = 1'000'000;

BoardOptions with_version(int version) { return {.protocol_version = version, .rider = std::nullopt}; }
BoardOptions with_burst(std::uint32_t frames) { return {.corrupt_burst = frames, .rider = std::nullopt}; }

/// A board and what it sent, decoded as the host's bridge decodes it.
struct Bench {
  config::SegwayConfig cfg;
  logging::EventLog events{"board-test", ""};
  std::vector<Packet> received;
  FrameDecoder host;
  std::unique_ptr<BoardEmulator> board;
  std::uint16_t seq = 0;
  std::int64_t now = 0;

  explicit Bench(BoardOptions o = {}) {
    cfg.initial_state << 0, 0.1, 0.1, 0, 0, 0;
    board = std::make_unique<BoardEmulator>(
        cfg, cfg.plant, o,
        [this](const std::uint8_t* w, std::size_t n) {
          host.feed(w, n, [&](const Packet& p) { received.push_back(p); });
          return n;
        },
        events);
    board->start(now);
  }
  void send(const Message& m) {
    std::uint8_t wire[kMaxFrame];
    const std::size_t n = encode(m, seq++, wire, sizeof wire);
    board->receive(wire, n, now);
  }
  /// Runs the board's ticks up to t (ns since its start), each on time.
  void run_to(std::int64_t t) {
    while (board->next_tick_ns() <= t) {
      now = board->next_tick_ns();
      board->tick(now);
    }
    now = t;
  }
  std::vector<Packet> of(MsgType type) const {
    std::vector<Packet> out;
    for (const auto& p : received)
      if (p.type == type) out.push_back(p);
    return out;
  }
};

TEST(BoardEmulator, AHelloOpensASessionAndEveryPeriodBringsASensorFrameOfTheHeldState) {
  Bench b;
  b.run_to(5 * kMs);
  EXPECT_TRUE(b.of(MsgType::kSensor).empty()) << "no SENSOR before a HELLO";
  b.send(Hello{.protocol_version = kProtocolVersion, .period_us = 1000, .watchdog_ms = 20});
  ASSERT_EQ(b.of(MsgType::kHelloAck).size(), 1u);
  EXPECT_EQ(std::get<HelloAck>(b.of(MsgType::kHelloAck)[0].msg).period_us, 1000u);
  EXPECT_EQ(b.board->next_tick_ns(), b.now + kMs) << "the first SENSOR one period after the ack";
  b.run_to(b.now + 10 * kMs);
  const auto frames = b.of(MsgType::kSensor);
  ASSERT_EQ(frames.size(), 10u);
  // On its stand until an enabled command: the initial state, φ1 = 0.1 rad as the IMU says it.
  EXPECT_TRUE(b.board->on_stand());
  EXPECT_NEAR(std::get<SensorFrame>(frames.back().msg).imu_angle_urad, 100000, 1);
  EXPECT_EQ(b.host.counters().crc_errors, 0u);
}

TEST(BoardEmulator, AnEnabledCommandReleasesTheMachineAndSilenceTripsTheWatchdog) {
  Bench b;
  b.send(Hello{.protocol_version = kProtocolVersion, .period_us = 1000, .watchdog_ms = 20});
  b.run_to(b.now + 3 * kMs);
  b.send(Command{.voltage_mv = 0, .flags = kCommandEnable, .sensor_seq = 0});
  b.run_to(b.now + 2 * kMs);
  EXPECT_FALSE(b.board->on_stand()) << "an enabled command arms the motor: the machine moves";
  EXPECT_TRUE(b.of(MsgType::kFault).empty());
  b.run_to(b.now + 30 * kMs);  // no command for 30 ms against a 20 ms watchdog
  const auto faults = b.of(MsgType::kFault);
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(std::get<Fault>(faults[0].msg).code, static_cast<std::uint8_t>(FaultCode::kWatchdog));
  EXPECT_EQ(b.board->counters().watchdog_trips, 1u);
  EXPECT_TRUE(std::get<SensorFrame>(b.of(MsgType::kSensor).back().msg).status & kStatusWatchdogTripped);
  // The pendulum, released at 0 V, falls forward: the IMU sees φ1 grow.
  EXPECT_GT(std::get<SensorFrame>(b.of(MsgType::kSensor).back().msg).imu_angle_urad, 100000);
}

TEST(BoardEmulator, ABoardOfAnotherVersionAcksWithItsOwnAndSendsNoSensorFrame) {
  Bench b(with_version(kProtocolVersion + 1));
  b.send(Hello{.protocol_version = kProtocolVersion, .period_us = 1000, .watchdog_ms = 20});
  ASSERT_EQ(b.of(MsgType::kHelloAck).size(), 1u);
  EXPECT_EQ(std::get<HelloAck>(b.of(MsgType::kHelloAck)[0].msg).protocol_version, kProtocolVersion + 1);
  b.run_to(b.now + 10 * kMs);
  EXPECT_TRUE(b.of(MsgType::kSensor).empty());
  EXPECT_EQ(b.board->counters().handshakes_refused, 1u);
}

TEST(BoardEmulator, ARequestedBurstCorruptsExactlyThatManySensorFramesAfterTheirCrc) {
  Bench b(with_burst(3));
  b.send(Hello{.protocol_version = kProtocolVersion, .period_us = 1000, .watchdog_ms = 20});
  b.run_to(b.now + 5 * kMs);
  b.board->request_corrupt_burst();
  b.run_to(b.now + 10 * kMs);
  EXPECT_EQ(b.board->counters().frames_corrupted, 3u);
  EXPECT_EQ(b.board->counters().bursts, 1u);
  // One changed byte is always a CRC-16 error at the host: never a frame the host uses.
  EXPECT_EQ(b.of(MsgType::kSensor).size(), 15u - 3u);
}

TEST(BoardEmulator, TheHostGoneEndsTheSessionAndANewHelloStartsAnother) {
  Bench b;
  b.send(Hello{.protocol_version = kProtocolVersion, .period_us = 1000, .watchdog_ms = 20});
  b.run_to(b.now + 5 * kMs);
  b.board->host_disconnected();
  EXPECT_FALSE(b.board->in_session());
  const std::size_t before = b.of(MsgType::kSensor).size();
  b.run_to(b.now + 5 * kMs);
  EXPECT_EQ(b.of(MsgType::kSensor).size(), before) << "no SENSOR without a session";
  b.send(Hello{.protocol_version = kProtocolVersion, .period_us = 2000, .watchdog_ms = 20});
  b.run_to(b.now + 10 * kMs);
  EXPECT_EQ(b.of(MsgType::kSensor).size(), before + 5) << "the new session's own period: 2 ms";
  EXPECT_EQ(b.board->counters().host_disconnects, 1u);
}

}  // namespace
}  // namespace segway::hw
