// The serial backend against a board played by this test on a pseudo-terminal, with the
// real codec: the handshake and its refusals, the loop path (no allocation), a silent board
// (timeout) and a closed line (disconnection).
#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <thread>

#include "alloc_counter.h"
#include "hardware/protocol.h"
#include "serial_backend.h"
#include "rt/thread.h"
#include "timing/periodic.h"
#include "timed.h"

using namespace segway;
using namespace segway::plant;
using namespace segway::hw;

namespace {
constexpr std::int64_t kPeriod = 1000000;

/// A board on the master side of a pty: answers HELLO, streams SENSOR frames each period
/// while `streaming`, counts the COMMANDs it gets.
struct FakeBoard {
  int master = -1, slave = -1;
  std::string device;
  std::uint16_t version = kProtocolVersion;
  std::uint32_t period_us = 1000;
  std::atomic<bool> streaming{true}, stop{false};
  std::atomic<int> commands{0}, enabled_commands{0};
  std::atomic<std::int16_t> last_mv{0};
  std::thread thread;

  FakeBoard() {
    char name[128];
    if (openpty(&master, &slave, name, nullptr, nullptr) == 0) device = name;
    fcntl(master, F_SETFL, O_NONBLOCK);
  }
  ~FakeBoard() {
    stop = true;
    if (thread.joinable()) thread.join();
    if (master >= 0) close(master);
    if (slave >= 0) close(slave);
  }
  void send(const Message& m) {
    static std::uint16_t seq = 0;
    std::uint8_t buf[kMaxFrame];
    const std::size_t n = encode(m, seq++, buf, sizeof buf);
    (void)!::write(master, buf, n);
  }
  void start() {
    thread = std::thread([this] {
      rt::apply_to_this_thread({10, -1, false});  // a board does not wait for a busy CPU (where permitted)
      FrameDecoder dec;
      bool session = false;
      std::int64_t next = timing::monotonic_ns() + kPeriod;
      std::uint32_t t_us = 0;
      std::int32_t wheel = 0;
      while (!stop) {
        // Sleep until the next frame is due or a command comes (ns precision: a poll() rounded
        // down to whole ms would spin, and at SCHED_FIFO starve the reader beside it).
        pollfd p{master, POLLIN, 0};
        const std::int64_t wait_ns = std::max<std::int64_t>(0, next - timing::monotonic_ns());
        const timespec ts{static_cast<time_t>(wait_ns / 1000000000), static_cast<long>(wait_ns % 1000000000)};
        ::ppoll(&p, 1, &ts, nullptr);
        std::uint8_t buf[256];
        const ssize_t n = ::read(master, buf, sizeof buf);
        if (n > 0)
          dec.feed(buf, static_cast<std::size_t>(n), [&](const Packet& pk) {
            if (pk.type == MsgType::kHello) {
              send(HelloAck{version, period_us, 4096, 8192, 24000});
              session = version == kProtocolVersion;
            } else if (pk.type == MsgType::kCommand) {
              ++commands;
              const auto& c = std::get<Command>(pk.msg);
              if (c.flags & kCommandEnable) ++enabled_commands;
              last_mv = c.voltage_mv;
            }
          });
        if (timing::monotonic_ns() >= next) {
          next += kPeriod;
          t_us += 1000;
          wheel += 3;  // a steady wheel rate relative to link 1
          if (session && streaming)
            send(SensorFrame{t_us, wheel, 0, 17453, 0, t_us, 24000, 0, kStatusMotorEnabled});
        }
      }
    });
  }
};

// The test's board is a normal-priority thread on a machine running other tests: a generous
// frame timeout, except where the timeout itself is under test.
config::SerialConfig serial_config(const std::string& device, int frame_timeout_periods = 50) {
  return {.device = device, .handshake_timeout_ms = 500, .frame_timeout_periods = frame_timeout_periods};
}

/// Waits (up to 2 s) until pred() holds: the test's board thread may be slow to run.
template <class Pred>
bool eventually(Pred pred) {
  for (int i = 0; i < 2000 && !pred(); ++i) timing::sleep_until_ns(timing::monotonic_ns() + 1000000);
  return pred();
}

BackendSetup setup() { return {.period_ns = kPeriod, .u0 = 24.0}; }
}  // namespace

TEST(SerialBackend, HandshakeThenTheBoardPacesReadsAndWritesAllocateNothing) {
  FakeBoard board;
  ASSERT_FALSE(board.device.empty());
  board.start();
  SerialBackend b(serial_config(board.device));
  ASSERT_EQ(b.configure(setup()), BackendError::kNone) << b.error_detail();
  EXPECT_EQ(b.board().wheel_counts_per_rev, 4096u);
  ASSERT_EQ(b.activate(), BackendError::kNone);
  Measurement m;
  ASSERT_EQ(b.read(m), BackendError::kNone) << b.error_detail();
  ASSERT_EQ(b.write(1.0), BackendError::kNone);
  std::int64_t prev = m.stamp_ns;
  double max_gap_ms = 0;
  {
    test::AllocationCounter guard;
    for (int k = 0; k < 300; ++k) {
      ASSERT_EQ(b.read(m), BackendError::kNone) << b.error_detail();
      ASSERT_EQ(b.write(k % 2 ? 30.0 : -2.5), BackendError::kNone);
      max_gap_ms = std::max(max_gap_ms, static_cast<double>(m.stamp_ns - prev) * 1e-6);
      prev = m.stamp_ns;
    }
    b.safe_state();
    EXPECT_EQ(guard.count(), 0u) << "read/write/safe_state on the loop path";
  }
  // A few more frames outside the guard: after a stall of this busy machine the rate loops
  // re-initialise (a board-time gap), and they settle within a few time constants.
  for (int k = 0; k < 50; ++k) ASSERT_EQ(b.read(m), BackendError::kNone) << b.error_detail();
  EXPECT_NEAR(m.x[kPhi1], 0.017453, 1e-9) << "φ1 from the IMU's µrad";
  const double steps = (m.x[kPhi0] - m.x[kPhi1]) / (2 * M_PI * 3.0 / 4096);  // the board adds 3 counts a frame
  EXPECT_GT(steps, 250.0) << "φ0 − φ1 from the counts";
  EXPECT_NEAR(steps, std::round(steps), 1e-6) << "a whole number of the board's steps";
  EXPECT_NEAR(m.x[kOmega0] - m.x[kOmega1], 2 * M_PI * 3.0 / 4096 * 1000, 0.2) << "the tracking loop's rate";
  std::cout << "longest gap between measurements: " << max_gap_ms << " ms\n";  // the machine's, not asserted
  b.safe_state();
  EXPECT_TRUE(eventually([&] { return board.commands.load() >= 300 && board.last_mv.load() == 0; }))
      << board.commands.load() << " commands, last " << board.last_mv.load() << " mV: the safe state is 0 V";
  const nlohmann::json s = b.summary();
  EXPECT_EQ(s["frames"]["crc_errors"], 0);
  EXPECT_GE(s["frames"]["sensor"].get<int>(), 300);
}

TEST(SerialBackend, TheVoltageIsClampedToTheBoundInTheBoardsMillivolts) {
  FakeBoard board;
  board.start();
  SerialBackend b(serial_config(board.device));
  ASSERT_EQ(b.configure({.period_ns = kPeriod, .u0 = 12.0}), BackendError::kNone) << b.error_detail();
  ASSERT_EQ(b.activate(), BackendError::kNone);
  ASSERT_EQ(b.write(30.0), BackendError::kNone);
  EXPECT_TRUE(eventually([&] { return board.last_mv.load() == 12000; })) << board.last_mv.load();
  ASSERT_EQ(b.write(NAN), BackendError::kNone);
  EXPECT_TRUE(eventually([&] { return board.last_mv.load() == 0; })) << "a non-finite voltage is 0 V";
}

TEST(SerialBackend, ASilentBoardIsATimeoutAfterTheFrameTimeoutAndAClosedLineADisconnection) {
  FakeBoard board;
  board.start();
  const std::string no_rt = rt::apply_to_this_thread({10, -1, false});  // the reader, too (restored below)
  SerialBackend b(serial_config(board.device, 5));
  ASSERT_EQ(b.configure(setup()), BackendError::kNone) << b.error_detail();
  ASSERT_EQ(b.activate(), BackendError::kNone);
  Measurement m;
  for (int k = 0; k < 20; ++k) ASSERT_EQ(b.read(m), BackendError::kNone) << b.error_detail();
  board.streaming = false;
  const std::int64_t t0 = timing::monotonic_ns();
  EXPECT_EQ(b.read(m), BackendError::kTimeout);
  const double waited_ms = static_cast<double>(timing::monotonic_ns() - t0) * 1e-6;
  if (segway::test::kTimed) EXPECT_LE(waited_ms, 5.5) << "frame_timeout_periods (5) after the last frame";
  EXPECT_GE(waited_ms, 3.0) << "not before";
  EXPECT_NE(std::string(b.error_detail()).find("no sensor frame"), std::string::npos);
  board.streaming = true;
  ASSERT_EQ(b.read(m), BackendError::kNone) << "frames again: the next read is fine";
  board.stop = true;
  board.thread.join();
  close(board.master);
  board.master = -1;
  EXPECT_EQ(b.read(m), BackendError::kDisconnected) << b.error_detail();
  sched_param sp{};
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
  (void)no_rt;
}

TEST(SerialBackend, AnotherProtocolVersionOrPeriodOrNoBoardIsRefusedAtTheHandshake) {
  // configure() against a board of `version` and `period_us` (or one that never answers): its error and detail.
  const auto handshake = [](std::uint16_t version, std::uint32_t period_us, bool answers) {
    FakeBoard board;
    board.version = version;
    board.period_us = period_us;
    if (answers) board.start();
    SerialBackend b(serial_config(board.device));
    const BackendError e = b.configure(setup());
    return std::pair{e, std::string(b.error_detail())};
  };
  const auto [version, d] = handshake(3, 1000, true);
  EXPECT_EQ(version, BackendError::kVersionMismatch);
  EXPECT_NE(d.find("version 3"), std::string::npos) << d;
  EXPECT_NE(d.find("version 1"), std::string::npos) << d;
  const auto [period, said] = handshake(kProtocolVersion, 2000, true);
  EXPECT_EQ(period, BackendError::kProtocol);
  EXPECT_NE(said.find("2000"), std::string::npos) << said;
  const auto [silent, nothing] = handshake(kProtocolVersion, 1000, false);
  EXPECT_EQ(silent, BackendError::kTimeout);
  EXPECT_NE(nothing.find("no answer to HELLO"), std::string::npos) << nothing;
  SerialBackend missing(serial_config("/nonexistent/tty"));
  EXPECT_EQ(missing.configure(setup()), BackendError::kConfig);
  EXPECT_NE(std::string(missing.error_detail()).find("/nonexistent/tty"), std::string::npos);
}
