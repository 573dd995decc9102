// segway-board-sim: a motor-board emulator. Speaks the serial protocol of docs/hardware.md on
// a pseudo-terminal and runs the segway (CVODE, zero-order hold) in real time behind it, with
// the board's imperfections (encoder resolution, IMU noise and bias, PWM steps, delay, lost
// and corrupted frames) chosen on the command line.
//
// The board itself (protocol, watchdog, physics, imperfections) is BoardEmulator, a library the
// tests share; this file is its pseudo-terminal and its options.
//
// Threading: two threads, as a board has its UART apart from its control loop. The receiver
// waits on the pty and hands what arrives, time-stamped on arrival, through a ring to the tick
// thread; at each tick that thread gives the board what came, integrates the past period with
// the voltage history that the commands made, and sends the SENSOR frame of the state at the
// tick. The tick thread never reads the pty: a read or poll that finds no input waits for the
// kernel's pending flip-buffer work (n_tty's tty_buffer_flush_work, an ordinary-priority
// kworker), and a service starting up at SCHED_FIFO on that CPU once held that work, and with
// it the board's frames, off for 5-20 ms. Nothing on the tick path allocates.
#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <thread>
#include <string>
#include <vector>

#include <spdlog/fmt/ranges.h>
#include <spdlog/spdlog.h>

#include "board_emulator.h"
#include "service/service.h"
#include "config/config.h"
#include "plant_scenario.h"
#include "rt/spsc_ring.h"
#include "timing/periodic.h"

namespace {

using namespace segway;
using namespace segway::hw;

/// SIGUSR1s received: each starts a burst of corrupted SENSOR frames (--corrupt-burst).
std::atomic<std::uint32_t> g_bursts_requested{0};

/// A number >= 0, with a refusal that reads well ("--imu-noise: must be a number >= 0 (got -1)").
CLI::Validator non_negative() {
  return CLI::Validator(
      [](std::string& v) -> std::string {
        char* end = nullptr;
        errno = 0;
        const double d = std::strtod(v.c_str(), &end);  // as std::stod, over the whole text
        if (!v.empty() && end == v.c_str() + v.size() && errno == 0 && std::isfinite(d) && d >= 0) return {};
        return "must be a number >= 0 (got " + v + ")";
      },
      "NUMBER >= 0");
}

/// The board's options, where its slave's symlink goes and how long it runs.
struct SimOptions : BoardOptions {
  std::string link;
  double duration = 0;  ///< [s]; 0: until SIGINT/SIGTERM
};

/// The pseudo-terminal: master side owned here, the slave's path for the host.
class Pty {
 public:
  Pty() {
    fd_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd_ < 0) throw std::runtime_error(std::string("posix_openpt: ") + std::strerror(errno));
    auto fail = [this](const std::string& why) {  // why is made (errno read) before the close
      ::close(fd_);
      throw std::runtime_error(why);
    };
    if (::grantpt(fd_) != 0 || ::unlockpt(fd_) != 0) fail(std::string("grantpt/unlockpt: ") + std::strerror(errno));
    const char* name = ::ptsname(fd_);
    if (!name) fail("ptsname failed");
    slave_ = name;
    // Raw mode on the slave's settings (no echo, no line discipline, 8 bit): they belong to
    // the pty pair and stay while the master is open, whoever opens the slave later.
    const int s = ::open(slave_.c_str(), O_RDWR | O_NOCTTY);
    if (s < 0) fail("cannot open " + slave_ + ": " + std::strerror(errno));
    termios t{};
    ::tcgetattr(s, &t);
    ::cfmakeraw(&t);
    ::cfsetispeed(&t, B921600);
    ::cfsetospeed(&t, B921600);
    const int rc = ::tcsetattr(s, TCSANOW, &t);
    ::close(s);
    if (rc != 0) fail("tcsetattr on " + slave_ + " failed");
  }
  ~Pty() { ::close(fd_); }
  Pty(const Pty&) = delete;
  Pty& operator=(const Pty&) = delete;
  int fd() const { return fd_; }
  const std::string& slave() const { return slave_; }

 private:
  int fd_ = -1;
  std::string slave_;
};

/// A symlink to the slave, replacing a stale link; removed on destruction.
class Link {
 public:
  Link(const std::string& path, const std::string& target) : path_(path) {
    if (path_.empty()) return;
    std::error_code ec;
    const auto st = std::filesystem::symlink_status(path_, ec);
    if (std::filesystem::is_symlink(st)) {
      std::filesystem::remove(path_, ec);
    } else if (std::filesystem::exists(st)) {
      throw std::invalid_argument("--link: '" + path_ + "' exists and is not a symlink");
    }
    if (::symlink(target.c_str(), path_.c_str()) != 0)
      throw std::invalid_argument("--link: cannot create '" + path_ + "': " + std::strerror(errno));
  }
  ~Link() {
    if (!path_.empty()) ::unlink(path_.c_str());
  }
  Link(const Link&) = delete;
  Link& operator=(const Link&) = delete;

 private:
  std::string path_;
};

/// The board on its pseudo-terminal: a receiver thread reads the pty (see the file comment) and
/// the tick thread (run()) hands what it read to the emulator before each tick.
class PtyBoard {
 public:
  PtyBoard(BoardEmulator& board, const Pty& pty, logging::EventLog& events)
      : board_(board), fd_(pty.fd()), events_(events), rx_(kRxSlots) {}

  int run(double duration_s) {
    const std::int64_t start = timing::monotonic_ns();
    board_.start(start);
    const std::int64_t end_ns = duration_s > 0 ? start + static_cast<std::int64_t>(duration_s * 1e9) : INT64_MAX;
    std::uint32_t bursts_seen = 0;
    std::thread receiver([this] { receive_loop(); });
    while (!service::stop_requested()) {
      timing::sleep_until_ns(board_.next_tick_ns());
      if (service::stop_requested()) break;
      take_received();
      const std::uint32_t bursts = g_bursts_requested.load(std::memory_order_relaxed);
      if (bursts != bursts_seen) {  // a SIGUSR1: the next corrupt_burst SENSOR frames
        bursts_seen = bursts;
        board_.request_corrupt_burst();
      }
      if (board_.tick(timing::monotonic_ns()) >= end_ns) break;
    }
    stop_.store(true, std::memory_order_relaxed);
    receiver.join();
    if (rx_.dropped() > 0)
      spdlog::warn("the receiver's ring was full {} times: those reads from the host were lost", rx_.dropped());
    return service::kExitOk;
  }

 private:
  /// What the receiver saw: bytes (time-stamped on arrival), or the host opening or closing
  /// the slave.
  struct Rx {
    enum Kind : std::uint8_t { kBytes, kConnected, kDisconnected } kind = kBytes;
    std::uint16_t size = 0;
    std::int64_t arrival_ns = 0;
    std::uint8_t bytes[512];
  };
  static constexpr std::size_t kRxSlots = 256;  // a quarter of a second of commands at 1 kHz, one read each

  /// The receiver thread: waits on the pty and reads what comes. While no host holds the slave
  /// open the master reports POLLHUP at once: then it looks once a millisecond (no busy wait).
  void receive_loop() {
    bool connected = false;
    Rx rx;
    auto disconnected = [&] {
      if (connected) push(Rx::kDisconnected);
      connected = false;
    };
    while (!stop_.load(std::memory_order_relaxed) && !service::stop_requested()) {
      pollfd p{fd_, POLLIN, 0};
      timespec ts{0, connected ? 100'000'000L : 0L};
      if (::ppoll(&p, 1, &ts, nullptr) < 0) continue;  // EINTR: a signal; the loop looks at the flags
      if (p.revents & POLLIN) {
        for (;;) {
          const ssize_t n = ::read(fd_, rx.bytes, sizeof rx.bytes);
          if (n > 0) {
            rx.kind = Rx::kBytes;
            rx.size = static_cast<std::uint16_t>(n);
            rx.arrival_ns = timing::monotonic_ns();
            rx_.push(rx);
            continue;
          }
          if (n < 0 && errno == EINTR) continue;
          if (n < 0 && errno == EIO) disconnected();
          break;  // EAGAIN, EIO or 0
        }
      }
      if (p.revents & (POLLHUP | POLLERR)) {
        disconnected();
        timing::sleep_until_ns(timing::monotonic_ns() + 1'000'000);
        continue;
      }
      if (!connected) {
        connected = true;
        push(Rx::kConnected);
      }
    }
  }

  void push(Rx::Kind kind) {
    Rx rx;
    rx.kind = kind;
    rx.arrival_ns = timing::monotonic_ns();
    rx_.push(rx);
  }

  /// The tick thread: what the receiver read since the last tick, in order.
  void take_received() {
    while (rx_.pop(taken_)) {
      switch (taken_.kind) {
        case Rx::kBytes: board_.receive(taken_.bytes, taken_.size, taken_.arrival_ns); break;
        case Rx::kConnected: events_.post("host_connected"); break;
        case Rx::kDisconnected: board_.host_disconnected(); break;
      }
    }
  }

  BoardEmulator& board_;
  int fd_;
  logging::EventLog& events_;
  rt::SpscRing<Rx> rx_;
  Rx taken_;
  std::atomic<bool> stop_{false};
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "segway-board-sim: a motor-board emulator on a pseudo-terminal (protocol: docs/hardware.md). Prints the "
      "slave's path as the first line on stdout, then runs the segway of the config in real time behind it."};
  service::StandardOptions so;
  app.add_option("--config", so.config,
                 "YAML configuration file (plant, initial_state, loop.period_us); " + service::config_search_help());
  app.add_option("--set", so.sets, "override a config key: key.path=value (repeatable)");
  app.add_option("--log-level", so.log_level, "trace, debug, info, warn, error, critical, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
  app.add_option("--events", so.events_file,
                 "JSON-lines events: handshake, handshake_refused, watchdog_trip, watchdog_clear, host_connected, "
                 "host_disconnected, frames (each second), solver_failure");
  app.add_option("--summary", so.summary_file, "write a JSON summary of the run here at exit");
  SimOptions o;
  app.add_option("--link", o.link, "also make a symlink to the slave here (a stale link is replaced; removed at exit)");
  app.add_option("--wheel-cpr", o.wheel_cpr, "motor encoder counts per wheel revolution")
      ->check(CLI::Range(1u, 0xFFFFFFFFu))->capture_default_str();
  app.add_option("--joint-cpr", o.joint_cpr, "inter-link joint encoder counts per revolution")
      ->check(CLI::Range(1u, 0xFFFFFFFFu))->capture_default_str();
  app.add_option("--imu-noise", o.imu_noise, "standard deviation of the IMU angle noise [rad]")
      ->check(non_negative())->capture_default_str();
  app.add_option("--imu-rate-noise", o.imu_rate_noise, "standard deviation of the IMU rate noise [rad/s]")
      ->check(non_negative())->capture_default_str();
  app.add_option("--imu-bias", o.imu_bias, "IMU angle bias [rad]")->check(CLI::Range(-1.0, 1.0))->capture_default_str();
  app.add_option("--pwm-steps", o.pwm_steps, "PWM resolution: voltage in steps of supply/N (0: ideal)")
      ->check(CLI::Range(0u, 1000000u))->capture_default_str();
  app.add_option("--delay-us", o.delay_us,
                 "transport delay of the commands (host to board): a command acts this long after it arrives [us]")
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{1'000'000}))->capture_default_str();
  app.add_option("--drop-rate", o.drop_rate, "probability that a SENSOR frame is not sent (its seq is spent)")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--corrupt-rate", o.corrupt_rate,
                 "probability that a SENSOR frame gets one byte changed after its CRC was computed")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--corrupt-burst", o.corrupt_burst,
                 "on each SIGUSR1, this many SENSOR frames in a row get one byte changed after their CRC (a burst of "
                 "line noise, for fault runs); below plant.serial.frame_timeout_periods the loop rides through it, "
                 "at or above it the bridge ends on a backend fault, as it must")
      ->check(CLI::Range(1u, 100000u))->capture_default_str();
  app.add_option("--watchdog-ms", o.watchdog_ms, "command watchdog when the HELLO asks for 0 [ms]")
      ->check(CLI::Range(1, 65535))->capture_default_str();
  app.add_option("--protocol-version", o.protocol_version, "the protocol version this board speaks")
      ->check(CLI::Range(0, 65535))->capture_default_str();
  app.add_option("--seed", o.seed, "seed of the noise, drops and corruption")->capture_default_str();
  app.add_flag("--free-run", o.free_run,
               "let the physics run from start-up; by default the segway is held at the config's initial state "
               "(on its stand) until the first enabled COMMAND arms the motor");
  app.add_option("--duration", o.duration, "how long to run [s] (0: until SIGINT/SIGTERM)")
      ->check(non_negative())->capture_default_str();
  std::vector<std::string> plant_sets;
  app.add_option("--plant-set", plant_sets,
                 "the machine's own physics: a plant.* key of the board's segway only (key.path=value, repeatable), "
                 "e.g. plant.link2.mass=80, while the host's services keep the config's model");
  std::string scenario_text;
  app.add_option("--scenario", scenario_text,
                 "rider:t=T,m2=KG: the rider (the upper link) becomes KG at T s of the board's physics time (from its "
                 "release off the stand); pushes are the simulated plant's (segway-plant --scenario)");
  service::parse_or_exit(app, argc, argv);
  SegwayParams physics;

  const config::SegwayConfig cfg = service::load_or_exit(
      "segway-board-sim", so, [&](const config::SegwayConfig& c) {
        if (c.plant.motor.u0 > 32.767)  // SENSOR and COMMAND carry ±32767 mV
          throw std::invalid_argument("plant.motor.u0: the board protocol carries at most 32.767 V");
        if (o.delay_us * 1000 >= std::int64_t(o.watchdog_ms) * 1'000'000)
          throw std::invalid_argument("--delay-us: must be shorter than --watchdog-ms");
        physics = plant_sets.empty()
                      ? c.plant
                      : config::load_plant_overrides(service::find_config(so.config), so.sets, plant_sets);
        (void)SegwayModel(physics);  // refused here, naming the parameter
        const plant::PlantScenario sc = plant::parse_scenario(scenario_text);
        if (!sc.pushes.empty() || sc.signal_push)
          throw std::invalid_argument("--scenario " + scenario_text + ": the board emulator takes rider:t=,m2= only "
                                      "(pushes are segway-plant's)");
        o.rider = sc.rider;
        if (o.rider) (void)SegwayModel(plant::after_rider_step(physics, *o.rider));
      });
  service::install_signal_handlers();
  {
    struct sigaction sa {};
    sa.sa_handler = [](int) { g_bursts_requested.fetch_add(1, std::memory_order_relaxed); };
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;
    sigaction(SIGUSR1, &sa, nullptr);
  }
  int rc = service::kExitFailure;
  try {
    logging::EventLog events("board-sim", so.events_file);
    Pty pty;
    std::printf("%s\n", pty.slave().c_str());
    std::fflush(stdout);
    std::unique_ptr<Link> link;
    try {
      link = std::make_unique<Link>(o.link, pty.slave());
    } catch (const std::invalid_argument& e) {
      std::fprintf(stderr, "segway-board-sim: %s\n", e.what());
      logging::shutdown();
      return service::kExitUsage;
    }
    if (!plant_sets.empty())
      spdlog::warn("the board's segway differs from the config's model (--plant-set {}): m2 = {} kg, c0 = {} N*m/rad",
                   fmt::join(plant_sets, " "), physics.m2, physics.c0);
    if (o.rider) spdlog::info("scenario: the rider becomes {} kg at t = {} s of the board's physics", o.rider->m2, o.rider->t);
    auto transmit = [fd = pty.fd()](const std::uint8_t* w, std::size_t n) {  // never waits for a full or gone pty
      const ssize_t r = ::write(fd, w, n);
      return r > 0 ? static_cast<std::size_t>(r) : std::size_t{0};
    };
    BoardEmulator emulator(cfg, physics, o, transmit, events);
    PtyBoard board(emulator, pty, events);
    spdlog::info("board emulator on {} (protocol v{}, period {} us, wheel {} / joint {} counts per rev)",
                 pty.slave(), o.protocol_version, cfg.loop.period_us, o.wheel_cpr, o.joint_cpr);
    char f[256];
    std::snprintf(f, sizeof f, R"("pty":"%s","version":%d,"period_us":%d)",
                  logging::json_escape(pty.slave()).c_str(), o.protocol_version, cfg.loop.period_us);
    events.emit("start", f);
    rc = board.run(o.duration);
    const std::string summary = emulator.summary_json();
    if (!so.summary_file.empty()) service::write_file(so.summary_file, summary);
    events.emit("stop");
    events.flush();
    spdlog::info("board emulator done");
  } catch (const std::exception& e) {
    spdlog::critical("segway-board-sim: {}", e.what());
    rc = service::kExitFailure;
  }
  logging::shutdown();
  return rc;
}
