#pragma once
/// @file
/// The motor board on a serial line (docs/hardware.md): termios on a tty, the protocol codec
/// and the sensor bridge of common/hardware. The board paces the loop: read() waits for its
/// next SENSOR frame (at most two control periods, else kTimeout); write() sends one COMMAND.
/// The loop path (read, write, safe_state) uses fixed buffers only: no allocation.

#include <optional>

#include "config/config.h"
#include "hardware/protocol.h"
#include "hardware/sensor_bridge.h"
#include "plant_backend.h"

namespace segway::plant {

class SerialBackend final : public PlantBackend {
 public:
  explicit SerialBackend(const config::SerialConfig& cfg);
  ~SerialBackend() override;
  SerialBackend(const SerialBackend&) = delete;  // owns the tty
  SerialBackend& operator=(const SerialBackend&) = delete;

  const char* name() const noexcept override { return "serial"; }
  BackendError configure(const BackendSetup& setup) override;
  BackendError activate() override;
  void deactivate() noexcept override;
  BackendError read(Measurement& m) noexcept override;
  BackendError write(double u) noexcept override;
  void safe_state() noexcept override;
  const char* error_detail() const noexcept override { return detail_; }
  nlohmann::json summary() const override;

  /// The board's answer to the handshake (after configure()).
  const hw::BoardInfo& board() const noexcept { return board_; }

 private:
  BackendError fail(BackendError e, const char* format, ...) noexcept __attribute__((format(printf, 3, 4)));
  /// Reads what the tty has and decodes it; sets got_sensor_ when a SENSOR frame came.
  BackendError drain_input() noexcept;
  BackendError send(const hw::Message& msg) noexcept;
  void on_packet(const hw::Packet& p) noexcept;
  /// False for a frame from a backlog (it arrived more than two periods later than the
  /// board's clock says it could have).
  bool fresh(const hw::SensorFrame& f, std::int64_t rx_ns) noexcept;

  const config::SerialConfig cfg_;
  BackendSetup setup_{};
  int fd_ = -1;
  hw::FrameDecoder decoder_;
  hw::SeqCounter tx_seq_;
  hw::BoardInfo board_{};
  std::optional<hw::SensorBridge> bridge_;
  std::optional<hw::HelloAck> ack_;    ///< set by on_packet during the handshake
  bool active_ = false;

  // The newest SENSOR frame and when its last byte arrived.
  hw::SensorFrame sensor_{};
  std::uint16_t sensor_seq_ = 0;
  bool got_sensor_ = false;
  std::int64_t sensor_rx_ns_ = 0;
  std::int64_t last_frame_ns_ = 0;    ///< host time of the last SENSOR frame (or of activation)
  std::uint64_t board_us_ = 0;        ///< board time unwrapped, since the first frame
  std::uint32_t last_board_us_ = 0;
  bool have_board_time_ = false;
  std::int64_t wire_ns_ = 0;          ///< time a SENSOR frame takes on the line at cfg_.baud (0 on a pty)
  bool pty_ = false;
  std::int64_t last_return_ns_ = 0;   ///< when read() last returned a measurement
  // Board clock → host clock: the smallest (arrival − board time) seen, let rise by the drift
  // two crystals may have. A frame that arrives much later than that is one from a backlog
  // (the bridge was stalled): old, so never used.
  bool have_offset_ = false;
  std::int64_t offset_ns_ = 0, offset_at_ns_ = 0;
  std::uint64_t stale_frames_ = 0, stale_run_ = 0;

  // Counters for the summary.
  std::uint64_t sensor_frames_ = 0, commands_sent_ = 0, tx_short_ = 0, board_faults_ = 0;
  std::uint64_t watchdog_trips_ = 0, unexpected_ = 0;
  bool watchdog_tripped_ = false;
  // The intervals between fresh SENSOR frames as they arrived (from the second of a run): how
  // near the line came to frame_timeout_periods.
  std::int64_t max_frame_gap_ns_ = 0;
  std::uint64_t gaps_over_2_periods_ = 0, gaps_over_5_periods_ = 0;
  std::uint64_t own_stalls_ = 0;  ///< waits for a frame that returned over a period late
  char detail_[200] = "";
};

}  // namespace segway::plant
