#include "serial_backend.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <utility>

#include "timing/periodic.h"

namespace segway::plant {

namespace {
speed_t baud_constant(int baud) {
  static constexpr std::pair<int, speed_t> kRates[] = {
      {9600, B9600},       {19200, B19200},     {38400, B38400},     {57600, B57600},
      {115200, B115200},   {230400, B230400},   {460800, B460800},   {500000, B500000},
      {576000, B576000},   {921600, B921600},   {1000000, B1000000}, {1152000, B1152000},
      {1500000, B1500000}, {2000000, B2000000}, {3000000, B3000000}, {4000000, B4000000}};
  for (const auto& [rate, constant] : kRates)
    if (rate == baud) return constant;
  return B0;
}
constexpr std::size_t kSensorWireBytes = hw::cobs_max_encoded(hw::SensorFrame::kPayload + hw::kPacketOverhead) + 1;
}  // namespace

// wire_ns_: 10 bits a byte on the line (start, 8 data, stop).
SerialBackend::SerialBackend(const config::SerialConfig& cfg)
    : cfg_(cfg), wire_ns_(static_cast<std::int64_t>(kSensorWireBytes) * 10 * 1000000000LL / std::max(cfg.baud, 1)) {}

SerialBackend::~SerialBackend() {
  deactivate();
  if (fd_ >= 0) ::close(fd_);
}

BackendError SerialBackend::fail(BackendError e, const char* format, ...) noexcept {
  va_list args;
  va_start(args, format);
  std::vsnprintf(detail_, sizeof detail_, format, args);
  va_end(args);
  return e;
}

BackendError SerialBackend::configure(const BackendSetup& setup) {
  setup_ = setup;
  if (setup.lockstep) return fail(BackendError::kConfig, "lockstep needs a simulated plant: a board runs in real time");
  const speed_t speed = baud_constant(cfg_.baud);
  if (speed == B0) return fail(BackendError::kConfig, "plant.serial.baud %d is not a rate termios knows", cfg_.baud);
  fd_ = ::open(cfg_.device.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) return fail(BackendError::kConfig, "cannot open %s: %s", cfg_.device.c_str(), std::strerror(errno));
  if (!::isatty(fd_)) return fail(BackendError::kConfig, "%s is not a tty", cfg_.device.c_str());
  // A pseudo-terminal (an emulator) has no line: its bytes take no time on a wire.
  struct stat st {};
  pty_ = ::fstat(fd_, &st) == 0 && major(st.st_rdev) >= 136 && major(st.st_rdev) <= 143;
  if (pty_) wire_ns_ = 0;
  termios tio{};
  if (tcgetattr(fd_, &tio) != 0) return fail(BackendError::kIo, "tcgetattr %s: %s", cfg_.device.c_str(), std::strerror(errno));
  cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cc[VMIN] = 1;  // with O_NONBLOCK: EAGAIN when empty, 0 only on a hang-up
  tio.c_cc[VTIME] = 0;
  cfsetispeed(&tio, speed);
  cfsetospeed(&tio, speed);
  if (tcsetattr(fd_, TCSANOW, &tio) != 0)
    return fail(BackendError::kIo, "tcsetattr %s: %s", cfg_.device.c_str(), std::strerror(errno));
  tcflush(fd_, TCIOFLUSH);

  // The handshake: HELLO until HELLO_ACK, every 100 ms, within handshake_timeout_ms.
  const hw::Hello hello{hw::kProtocolVersion, static_cast<std::uint32_t>(setup.period_ns / 1000),
                        static_cast<std::uint16_t>(cfg_.watchdog_ms)};
  const std::int64_t give_up = timing::monotonic_ns() + cfg_.handshake_timeout_ms * 1000000LL;
  std::int64_t resend = 0;
  ack_.reset();
  while (!ack_) {
    const std::int64_t now = timing::monotonic_ns();
    if (now >= give_up)
      return fail(BackendError::kTimeout, "no answer to HELLO from %s within %d ms (is a board there?)",
                  cfg_.device.c_str(), cfg_.handshake_timeout_ms);
    if (now >= resend) {
      if (const BackendError e = send(hello); e != BackendError::kNone) return e;
      resend = now + 100000000;
    }
    pollfd p{fd_, POLLIN, 0};
    const int wait_ms = static_cast<int>(std::max<std::int64_t>(1, (std::min(resend, give_up) - now) / 1000000));
    if (::poll(&p, 1, wait_ms) < 0 && errno != EINTR)
      return fail(BackendError::kIo, "poll %s: %s", cfg_.device.c_str(), std::strerror(errno));
    if (const BackendError e = drain_input(); e != BackendError::kNone) return e;
  }
  if (ack_->protocol_version != hw::kProtocolVersion)
    return fail(BackendError::kVersionMismatch,
                "the board on %s speaks protocol version %u, this bridge speaks version %u: refused",
                cfg_.device.c_str(), static_cast<unsigned>(ack_->protocol_version),
                static_cast<unsigned>(hw::kProtocolVersion));
  if (static_cast<std::int64_t>(ack_->period_us) * 1000 != setup.period_ns)
    return fail(BackendError::kProtocol, "the board sends a sensor frame every %u µs, the loop runs at %lld µs",
                static_cast<unsigned>(ack_->period_us), static_cast<long long>(setup.period_ns / 1000));
  board_ = hw::BoardInfo::from(*ack_);
  try {
    bridge_.emplace(board_, hw::BridgeConfig{cfg_.rate_bandwidth_hz, 0.05});
  } catch (const std::exception& e) {
    return fail(BackendError::kProtocol, "the board's handshake is unusable: %s", e.what());
  }
  return BackendError::kNone;
}

BackendError SerialBackend::activate() {
  if (fd_ < 0 || !bridge_) return fail(BackendError::kConfig, "activate before configure");
  bridge_->reset();
  got_sensor_ = false;
  have_offset_ = false;
  last_return_ns_ = 0;
  have_board_time_ = false;
  board_us_ = 0;
  last_frame_ns_ = timing::monotonic_ns();
  active_ = true;
  // 0 V with the driver off: the first write() arms it (and from then the board's watchdog
  // expects a command every period). A loop that starts under a latched SAFE_STOP never
  // writes, so a board on its stand stays there until the operator's reset.
  return send(hw::Command{0, 0, sensor_seq_});
}

void SerialBackend::deactivate() noexcept {
  if (fd_ >= 0 && (active_ || ack_)) safe_state();
  active_ = false;
}

void SerialBackend::on_packet(const hw::Packet& p) noexcept {
  switch (p.type) {
    case hw::MsgType::kSensor: {
      sensor_ = std::get<hw::SensorFrame>(p.msg);
      sensor_seq_ = p.seq;
      got_sensor_ = true;
      ++sensor_frames_;
      const bool tripped = sensor_.status & hw::kStatusWatchdogTripped;
      if (tripped && !watchdog_tripped_) ++watchdog_trips_;
      watchdog_tripped_ = tripped;
      break;
    }
    case hw::MsgType::kHelloAck: ack_ = std::get<hw::HelloAck>(p.msg); break;
    case hw::MsgType::kFault: ++board_faults_; break;
    case hw::MsgType::kHeartbeatAck: break;
    default: ++unexpected_; break;  // a host-to-board type: another host on the line?
  }
}

BackendError SerialBackend::drain_input() noexcept {
  std::uint8_t buf[512];
  for (;;) {
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n > 0) {
      decoder_.feed(buf, static_cast<std::size_t>(n), [this](const hw::Packet& p) { on_packet(p); });
      if (got_sensor_) sensor_rx_ns_ = timing::monotonic_ns();
      continue;
    }
    if (n == 0) return fail(BackendError::kDisconnected, "%s: the board's end closed", cfg_.device.c_str());
    if (errno == EAGAIN || errno == EWOULDBLOCK) return BackendError::kNone;
    if (errno == EINTR) continue;
    if (errno == EIO) return fail(BackendError::kDisconnected, "%s: the board's end closed (EIO)", cfg_.device.c_str());
    return fail(BackendError::kIo, "read %s: %s", cfg_.device.c_str(), std::strerror(errno));
  }
}

BackendError SerialBackend::read(Measurement& m) noexcept {
  // A frame every period; frame_timeout_periods without one is the board's fault. When this
  // thread itself comes late (it was stalled or preempted), the board gets that long from now;
  // and so when its wait below returns more than a period after it asked: a host that stopped
  // running this CPU (traced on this VM: both vCPUs idle for 15 ms) also held the line's bytes
  // in the kernel's flip buffer, which the worker delivers only once it runs again.
  const std::int64_t entry = timing::monotonic_ns();
  const std::int64_t timeout = cfg_.frame_timeout_periods * setup_.period_ns;
  const bool late_self = last_return_ns_ != 0 && entry - last_return_ns_ > setup_.period_ns;
  std::int64_t deadline = (late_self ? entry : last_frame_ns_) + timeout;
  for (;;) {
    got_sensor_ = false;
    if (const BackendError e = drain_input(); e != BackendError::kNone) return e;
    if (got_sensor_ && fresh(sensor_, sensor_rx_ns_)) break;
    const std::int64_t now = timing::monotonic_ns();
    if (now >= deadline)
      return fail(BackendError::kTimeout, "no sensor frame from %s for %lld µs (plant.serial.frame_timeout_periods %d)",
                  cfg_.device.c_str(), static_cast<long long>((now - (deadline - timeout)) / 1000),
                  cfg_.frame_timeout_periods);
    pollfd p{fd_, POLLIN, 0};
    const std::int64_t wait_ns = std::min<std::int64_t>(deadline - now, 999999999);
    timespec ts{0, static_cast<long>(wait_ns)};
    const int r = ::ppoll(&p, 1, &ts, nullptr);
    if (const std::int64_t woke = timing::monotonic_ns(); woke - now > wait_ns + setup_.period_ns) {
      ++own_stalls_;  // this thread overslept: not the board's time
      deadline = woke + timeout;
    }
    if (r < 0 && errno != EINTR) return fail(BackendError::kIo, "poll %s: %s", cfg_.device.c_str(), std::strerror(errno));
    if (r > 0 && (p.revents & (POLLHUP | POLLERR)) && !(p.revents & POLLIN))
      return fail(BackendError::kDisconnected, "%s: the board's end closed (hang-up)", cfg_.device.c_str());
  }
  if (have_board_time_) {  // not the run's first frame
    const std::int64_t gap = sensor_rx_ns_ - last_frame_ns_;
    max_frame_gap_ns_ = std::max(max_frame_gap_ns_, gap);
    gaps_over_2_periods_ += gap > 2 * setup_.period_ns;
    gaps_over_5_periods_ += gap > 5 * setup_.period_ns;
  }
  last_frame_ns_ = sensor_rx_ns_;
  if (!have_board_time_) {
    have_board_time_ = true;
    last_board_us_ = sensor_.board_time_us;
  }
  board_us_ += static_cast<std::uint32_t>(sensor_.board_time_us - last_board_us_);  // wrap-around safe
  last_board_us_ = sensor_.board_time_us;
  m.t = static_cast<double>(board_us_) * 1e-6;
  m.x = bridge_->update(sensor_);
  // The instant the board sampled: the frame's last byte minus its time on the line.
  m.stamp_ns = sensor_rx_ns_ - wire_ns_;
  last_return_ns_ = timing::monotonic_ns();
  return BackendError::kNone;
}

bool SerialBackend::fresh(const hw::SensorFrame& f, std::int64_t rx_ns) noexcept {
  // Arrival − board time is the clock offset plus this frame's delay. Its minimum, allowed
  // to rise by 200 ppm of elapsed time (two crystals' drift), is the offset plus the
  // smallest delay; a frame much later than that comes from a backlog.
  const std::int64_t offset = rx_ns - static_cast<std::int64_t>(f.board_time_us) * 1000;
  const std::int64_t floor = offset_ns_ + (rx_ns - offset_at_ns_) / 5000;
  // A backlog is at most what the tty buffers hold (a few hundred frames); a longer run of
  // "late" frames means the board's clock moved (its 32-bit µs wrapped, or it restarted).
  if (!have_offset_ || offset <= floor || stale_run_ > 1000) {
    have_offset_ = true;
    offset_ns_ = offset;
    offset_at_ns_ = rx_ns;
    stale_run_ = 0;
    return true;
  }
  if (offset - floor > 2 * setup_.period_ns) {
    ++stale_frames_;  // the state it shows is gone
    ++stale_run_;
    return false;
  }
  stale_run_ = 0;
  return true;
}

BackendError SerialBackend::send(const hw::Message& msg) noexcept {
  std::uint8_t frame[hw::kMaxFrame];
  const std::size_t n = hw::encode(msg, tx_seq_.next(), frame, sizeof frame);
  const ssize_t w = ::write(fd_, frame, n);
  if (w == static_cast<ssize_t>(n)) return BackendError::kNone;
  if (w >= 0 || errno == EAGAIN || errno == EWOULDBLOCK) {
    ++tx_short_;  // the line is full: the board sees a framing error and waits for the next
    return BackendError::kNone;
  }
  if (errno == EIO) return fail(BackendError::kDisconnected, "%s: the board's end closed (EIO on write)", cfg_.device.c_str());
  return fail(BackendError::kIo, "write %s: %s", cfg_.device.c_str(), std::strerror(errno));
}

BackendError SerialBackend::write(double u) noexcept {
  const std::int16_t mv = hw::SensorBridge::voltage_to_board(u, setup_.u0, board_.max_voltage_mv);
  ++commands_sent_;
  return send(hw::Command{mv, hw::kCommandEnable, sensor_seq_});
}

void SerialBackend::safe_state() noexcept {
  ++commands_sent_;
  send(hw::Command{0, 0, sensor_seq_});
}

nlohmann::json SerialBackend::summary() const {
  const hw::DecoderCounters& c = decoder_.counters();
  return {{"name", name()},
          {"device", cfg_.device},
          {"baud", cfg_.baud},
          {"pty", pty_},
          {"wire_ns", wire_ns_},
          {"protocol_version", hw::kProtocolVersion},
          {"board",
           {{"protocol_version", board_.protocol_version},
            {"period_us", board_.period_us},
            {"wheel_counts_per_rev", board_.wheel_counts_per_rev},
            {"joint_counts_per_rev", board_.joint_counts_per_rev},
            {"max_voltage_mv", board_.max_voltage_mv}}},
          {"frames",
           {{"received", c.packets_ok},
            {"sensor", sensor_frames_},
            {"crc_errors", c.crc_errors},
            {"framing_errors", c.framing_errors},
            {"lost", c.lost},
            {"bytes", c.bytes},
            {"commands_sent", commands_sent_},
            {"tx_short_writes", tx_short_},
            {"unexpected", unexpected_}}},
          {"frame_gaps",
           {{"max_us", static_cast<double>(max_frame_gap_ns_) * 1e-3},
            {"over_2_periods", gaps_over_2_periods_},
            {"over_5_periods", gaps_over_5_periods_},
            {"own_stalls", own_stalls_}}},
          {"stale_frames", stale_frames_},
          {"board_faults", board_faults_},
          {"watchdog_trips", watchdog_trips_},
          {"bridge_resyncs", bridge_ ? bridge_->resyncs() : 0}};
}

}  // namespace segway::plant
