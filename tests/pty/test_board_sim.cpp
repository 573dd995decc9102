// The real segway-board-sim executable, driven over its pseudo-terminal by this test acting
// as the host with the project's codec.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <deque>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "hardware/protocol.h"
#include "process.h"
#include "timed.h"

namespace segway::hw {
namespace {

using test::monotonic_ns;

std::string out_path(const std::string& name) { return std::string(SEGWAY_TEST_OUT) + "/board_sim_" + name; }

/// segway-board-sim's argv on the deployed config, then `args` and `extra`.
std::vector<std::string> board_argv(const std::vector<std::string>& args, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> argv = {SEGWAY_BOARD_SIM_BIN, "--config", SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml"};
  argv.insert(argv.end(), args.begin(), args.end());
  argv.insert(argv.end(), extra.begin(), extra.end());
  return argv;
}

/// The emulator, started with a --link we wait for.
struct Board {
  std::string name, link, log, summary, events;
  std::unique_ptr<test::Process> proc;

  Board(const std::string& n, std::vector<std::string> extra)
      : name(n), link(out_path(n + ".pty")), log(out_path(n + ".log")), summary(out_path(n + ".summary.json")),
        events(out_path(n + ".events.jsonl")) {
    std::filesystem::remove(summary);
    proc = std::make_unique<test::Process>(board_argv({"--link", link, "--summary", summary, "--events", events}, extra), log);
  }
  bool wait_ready(double timeout_s = 10) {
    const std::int64_t until = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
    while (monotonic_ns() < until) {
      std::error_code ec;
      if (std::filesystem::is_symlink(link, ec) && std::filesystem::exists(link, ec)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  }
  nlohmann::json stop_and_summary() {
    EXPECT_EQ(proc->stop(), 0) << test::read_file(log);
    return nlohmann::json::parse(test::read_file(summary));
  }
};

/// The host side: the slave opened raw, the codec, a seq counter.
class Host {
 public:
  /// The host on `b`'s link once the board has made it (else not ok()).
  explicit Host(Board& b) : Host(b.wait_ready() ? b.link : std::string()) {}
  explicit Host(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd_ < 0) return;
    termios t{};
    ::tcgetattr(fd_, &t);
    ::cfmakeraw(&t);
    ::tcsetattr(fd_, TCSANOW, &t);
  }
  ~Host() { close(); }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  bool ok() const { return fd_ >= 0; }

  void send(const Message& m) {
    std::uint8_t w[kMaxFrame];
    const std::size_t n = encode(m, seq_.next(), w, sizeof w);
    ASSERT_EQ(::write(fd_, w, n), static_cast<ssize_t>(n));
  }

  /// Reads for up to timeout_s, calling on(packet, arrival_ns) for each; stops early when it
  /// returns true (packets not yet delivered are kept for the next call). Returns whether it stopped early.
  bool read_until(double timeout_s, const std::function<bool(const Packet&, std::int64_t)>& on) {
    const std::int64_t until = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
    std::uint8_t buf[512];
    for (;;) {
      while (!backlog_.empty()) {
        const auto [p, t] = backlog_.front();
        backlog_.pop_front();
        if (on(p, t)) return true;
      }
      const std::int64_t now = monotonic_ns();
      if (now >= until) return false;
      pollfd pf{fd_, POLLIN, 0};
      ::poll(&pf, 1, static_cast<int>((until - now) / 1'000'000) + 1);
      if (!(pf.revents & POLLIN)) {
        if (pf.revents & (POLLHUP | POLLERR)) return false;
        continue;
      }
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n <= 0) {
        if (n < 0 && errno == EAGAIN) continue;
        return false;
      }
      const std::int64_t t = monotonic_ns();
      decoder_.feed(buf, static_cast<std::size_t>(n), [&](const Packet& p) { backlog_.emplace_back(p, t); });
    }
  }

  std::optional<Packet> wait_for(MsgType type, double timeout_s, std::int64_t* at = nullptr) {
    std::optional<Packet> got;
    read_until(timeout_s, [&](const Packet& p, std::int64_t t) {
      if (p.type != type) return false;
      got = p;
      if (at) *at = t;
      return true;
    });
    return got;
  }

  std::optional<HelloAck> handshake(std::uint16_t version = kProtocolVersion, std::uint32_t period_us = 1000,
                                    std::uint16_t watchdog_ms = 0) {
    send(Hello{.protocol_version = version, .period_us = period_us, .watchdog_ms = watchdog_ms});
    const auto p = wait_for(MsgType::kHelloAck, 2.0);
    if (!p) return std::nullopt;
    return std::get<HelloAck>(p->msg);
  }

  const DecoderCounters& counters() const { return decoder_.counters(); }
  FrameDecoder& decoder() { return decoder_; }

 private:
  int fd_ = -1;
  SeqCounter seq_;
  FrameDecoder decoder_;
  std::deque<std::pair<Packet, std::int64_t>> backlog_;
};

TEST(BoardSim, PrintsTheSlavePathFirstAndHandshakes) {
  Board b("handshake", {"--wheel-cpr", "4096", "--joint-cpr", "8000"});
  ASSERT_TRUE(b.wait_ready()) << test::read_file(b.log);
  const std::string first_line = test::read_file(b.log).substr(0, test::read_file(b.log).find('\n'));
  EXPECT_EQ(first_line, std::filesystem::read_symlink(b.link).string());
  EXPECT_EQ(first_line.rfind("/dev/pts/", 0), 0u) << first_line;

  Host h(b.link);
  ASSERT_TRUE(h.ok());
  const auto ack = h.handshake(kProtocolVersion, 1000, 60000);  // no watchdog FAULT to spend a seq
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->protocol_version, kProtocolVersion);
  EXPECT_EQ(ack->period_us, 1000u);
  EXPECT_EQ(ack->wheel_counts_per_rev, 4096u);
  EXPECT_EQ(ack->joint_counts_per_rev, 8000u);
  EXPECT_EQ(ack->max_voltage_mv, 24000);

  // Sensor frames at the period: count over 0.5 s.
  int frames = 0, exact_steps = 0, odd_steps = 0;
  std::optional<std::uint32_t> last_time;
  h.wait_for(MsgType::kSensor, 1.0);
  const std::int64_t t0 = monotonic_ns();
  h.read_until(0.5, [&](const Packet& p, std::int64_t) {
    if (p.type != MsgType::kSensor) return false;
    ++frames;
    const auto& s = std::get<SensorFrame>(p.msg);
    // The board's own clock: one period per frame (a tick the board overran is skipped, not
    // sent late, so a step may be a whole multiple of the period, never anything else).
    if (last_time) {
      const std::uint32_t step = s.board_time_us - *last_time;
      exact_steps += step == 1000u;
      odd_steps += step % 1000u != 0 || step == 0;
    }
    last_time = s.board_time_us;
    EXPECT_EQ(s.supply_mv, 24000);
    EXPECT_EQ(s.applied_mv, 0);  // no command yet: motor off
    return false;
  });
  const double elapsed = double(monotonic_ns() - t0) * 1e-9;
  EXPECT_NEAR(frames, 500 * elapsed / 0.5, 50) << "in " << elapsed << " s";
  EXPECT_EQ(odd_steps, 0);
  EXPECT_GE(exact_steps, 0.95 * (frames - 1));
  EXPECT_EQ(h.counters().crc_errors + h.counters().framing_errors, 0u);
  EXPECT_EQ(h.counters().lost, 0u);

  // Heartbeat echo.
  h.send(Heartbeat{.host_time_us = 0xDEADBEEF});
  const auto hb = h.wait_for(MsgType::kHeartbeatAck, 1.0);
  ASSERT_TRUE(hb);
  EXPECT_EQ(std::get<HeartbeatAck>(hb->msg).host_time_us, 0xDEADBEEFu);

  const auto s = b.stop_and_summary();
  EXPECT_EQ(s["handshakes"], 1);
  EXPECT_GE(s["frames_sent"].get<int>(), frames);
  EXPECT_EQ(s["crc_errors"], 0);
  EXPECT_FALSE(std::filesystem::exists(std::filesystem::symlink_status(b.link))) << "link left behind";
}

TEST(BoardSim, WatchdogTripsWithoutCommandsAndClearsOnTheNext) {
  Board b("watchdog", {});
  Host h(b);
  ASSERT_TRUE(h.ok()) << test::read_file(b.log);
  ASSERT_TRUE(h.handshake(kProtocolVersion, 1000, 50));  // 50 ms watchdog from the HELLO
  // Not armed yet: the motor is off until the first enabled COMMAND, so nothing to guard.
  EXPECT_FALSE(h.wait_for(MsgType::kFault, 0.15)) << "the watchdog ran before the motor was armed";
  const std::int64_t t_hello = monotonic_ns();
  h.send(Command{.voltage_mv = 0, .flags = kCommandEnable, .sensor_seq = 0});  // arms it

  std::int64_t t_fault = 0;
  const auto fault = h.wait_for(MsgType::kFault, 1.0, &t_fault);
  ASSERT_TRUE(fault);
  EXPECT_EQ(std::get<Fault>(fault->msg).code, static_cast<std::uint8_t>(FaultCode::kWatchdog));
  const double after_ms = double(t_fault - t_hello) * 1e-6;
  EXPECT_GE(after_ms, 50.0) << "not before the watchdog's 50 ms";
  if (segway::test::kTimed) {
    EXPECT_LE(after_ms, 150.0);
  }
  auto sensor = h.wait_for(MsgType::kSensor, 1.0);
  ASSERT_TRUE(sensor);
  EXPECT_TRUE(std::get<SensorFrame>(sensor->msg).status & kStatusWatchdogTripped);

  EXPECT_FALSE(h.wait_for(MsgType::kFault, 0.2)) << "one FAULT per trip, not one per period";

  // A valid command clears it, and the board applies it.
  h.send(Command{.voltage_mv = 1500, .flags = kCommandEnable, .sensor_seq = sensor->seq});
  EXPECT_TRUE(h.read_until(1.0, [&](const Packet& p, std::int64_t) {
    if (p.type != MsgType::kSensor) return false;
    const auto& s = std::get<SensorFrame>(p.msg);
    return (s.status & kStatusWatchdogTripped) == 0 && s.applied_mv == 1500 && (s.status & kStatusMotorEnabled) != 0;
  })) << "cleared";
  // Fed every frame for 0.2 s: no trip. ENABLE=0 is the safe state: 0 V.
  int faults = 0;
  h.read_until(0.2, [&](const Packet& p, std::int64_t) {
    faults += p.type == MsgType::kFault;
    if (p.type == MsgType::kSensor) h.send(Command{.voltage_mv = 1500, .flags = 0, .sensor_seq = p.seq});
    return false;
  });
  EXPECT_EQ(faults, 0);
  sensor = h.wait_for(MsgType::kSensor, 1.0);
  ASSERT_TRUE(sensor);
  EXPECT_EQ(std::get<SensorFrame>(sensor->msg).applied_mv, 0);
  EXPECT_FALSE(std::get<SensorFrame>(sensor->msg).status & kStatusMotorEnabled);
  // The driver off disarms it: silence after ENABLE = 0 is no trip (the host's safe state,
  // then a while before it closes the port).
  EXPECT_FALSE(h.wait_for(MsgType::kFault, 0.2)) << "a watchdog trip with the motor off";
  // Driven again, then silence: a second trip.
  h.send(Command{.voltage_mv = 0, .flags = kCommandEnable, .sensor_seq = sensor->seq});
  ASSERT_TRUE(h.wait_for(MsgType::kFault, 1.0));

  const auto s = b.stop_and_summary();
  EXPECT_EQ(s["watchdog_trips"], 2);
  const std::string ev = test::read_file(b.events);
  for (const char* e : {"\"watchdog_trip\"", "\"watchdog_clear\"", "\"handshake\""})
    EXPECT_NE(ev.find(e), std::string::npos) << e;
}

TEST(BoardSim, ABoardOfAnotherVersionAcksWithItsOwnAndSendsNothing) {
  Board b("version", {"--protocol-version", "2"});
  Host h(b);
  ASSERT_TRUE(h.ok()) << test::read_file(b.log);
  const auto ack = h.handshake(kProtocolVersion);
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->protocol_version, 2);
  EXPECT_FALSE(h.wait_for(MsgType::kSensor, 0.2));  // no session: no sensor frames
  const auto s = b.stop_and_summary();
  EXPECT_EQ(s["handshakes_refused"], 1);
  EXPECT_EQ(s["handshakes"], 0);
  EXPECT_EQ(s["frames_sent"], 0);
}

TEST(BoardSim, CorruptedFramesAreCrcErrorsAtTheHostAndNoneIsUsed) {
  Board b("corrupt", {"--corrupt-rate", "0.2", "--seed", "7"});
  Host h(b);
  ASSERT_TRUE(h.ok()) << test::read_file(b.log);
  ASSERT_TRUE(h.handshake(kProtocolVersion, 1000, 60000));  // only SENSOR frames spend seqs
  int sensors = 0;
  bool consistent = true;
  std::optional<std::pair<std::uint16_t, std::uint32_t>> prev;
  h.read_until(1.0, [&](const Packet& p, std::int64_t) {
    if (p.type != MsgType::kSensor) return false;
    ++sensors;
    const auto& s = std::get<SensorFrame>(p.msg);
    // Every frame used is intact: its board time is a whole number of periods on, at least
    // as many as its seq distance (more when the board overran and skipped a tick).
    if (prev) {
      const std::uint32_t dt = s.board_time_us - prev->second;
      if (dt % 1000u != 0 || dt < 1000u * std::uint16_t(p.seq - prev->first)) consistent = false;
    }
    if (s.supply_mv != 24000 || s.imu_time_us != s.board_time_us) consistent = false;
    prev = {p.seq, s.board_time_us};
    return false;
  });
  EXPECT_TRUE(consistent);
  const auto s = b.stop_and_summary();
  const auto corrupted = s["frames_corrupted"].get<std::uint64_t>();
  const auto sent = s["frames_sent"].get<std::uint64_t>();
  EXPECT_NEAR(double(corrupted) / double(sent), 0.2, 0.06);
  EXPECT_GT(h.counters().crc_errors, 0u);
  EXPECT_NEAR(double(h.counters().crc_errors), double(corrupted), 3.0);  // the last ones may be in flight
  EXPECT_EQ(h.counters().framing_errors, 0u);
  EXPECT_NEAR(double(h.counters().lost), double(h.counters().crc_errors), 2.0);  // each bad frame is a seq gap
  EXPECT_GT(sensors, 500);
}

TEST(BoardSim, AHostMayReconnectWithANewHello) {
  Board b("reconnect", {});
  {
    Host h(b);
    ASSERT_TRUE(h.ok()) << test::read_file(b.log);
    ASSERT_TRUE(h.handshake());
    ASSERT_TRUE(h.wait_for(MsgType::kSensor, 1.0));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  Host h2(b.link);
  ASSERT_TRUE(h2.ok());
  EXPECT_FALSE(h2.wait_for(MsgType::kSensor, 0.1));  // the session ended with the host
  ASSERT_TRUE(h2.handshake());
  EXPECT_TRUE(h2.wait_for(MsgType::kSensor, 1.0));
  const auto s = b.stop_and_summary();
  EXPECT_EQ(s["handshakes"], 2);
  EXPECT_GE(s["host_disconnects"].get<int>(), 1);
  EXPECT_NE(test::read_file(b.events).find("\"host_disconnected\""), std::string::npos);
}

TEST(BoardSim, RefusesBadOptionsNamingThem) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--drop-rate", "1.5"}, "--drop-rate"},      {{"--corrupt-rate", "-0.1"}, "--corrupt-rate"},
      {{"--wheel-cpr", "0"}, "--wheel-cpr"},        {{"--joint-cpr", "0"}, "--joint-cpr"},
      {{"--imu-noise", "-1"}, "--imu-noise"},       {{"--imu-rate-noise", "-0.5"}, "--imu-rate-noise"},
      {{"--delay-us", "-5"}, "--delay-us"},         {{"--duration", "-1"}, "--duration"},
      {{"--delay-us", "30000"}, "--delay-us"},  // longer than the watchdog
      {{"--plant-set", "plant.serial.device=/dev/null"}, "--plant-set"},  // not a model key
      {{"--plant-set", "plant.link2.mass=-3"}, "plant.link2.mass"},
      {{"--scenario", "push:t=1,torque=5,ms=10"}, "--scenario"},  // the simulated plant's, not the board's
      {{"--scenario", "rider:t=1,m2=0"}, "m2"},
  };
  int i = 0;
  for (const auto& [args, option] : cases) {
    const std::string log = out_path("bad" + std::to_string(i++) + ".log");
    test::Process p(board_argv(args), log);
    EXPECT_EQ(p.wait(10), 2) << option;
    EXPECT_NE(test::read_file(log).find(option), std::string::npos) << test::read_file(log);
  }
}

}  // namespace
}  // namespace segway::hw
