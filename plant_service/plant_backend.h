#pragma once
/// @file
/// The hardware boundary inside plant_service, in the shape of ros2_control's
/// SystemInterface: a lifecycle (configure → activate → deactivate), read() of a
/// measurement stamped by the backend's own clock, write() of one voltage per control
/// period, an explicit safe state, and typed errors the loop acts on. The DDS side never
/// knows whether the backend is the SUNDIALS simulation or a motor board on a serial line.
///
/// Threads: everything is called from the loop thread. read(), write() and safe_state() are
/// the loop path: bounded time, no allocation, no locks, no logging.

#include <cstdint>

#include <nlohmann/json.hpp>

#include "model/segway_model.h"

namespace segway::plant {

/// What went wrong in a backend call; the loop flags the state, commands the safe state,
/// reports a `backend_fault` event and exits with service::kExitBackendFault.
enum class BackendError : std::uint8_t {
  kNone,
  kConfig,           ///< a setting the backend cannot use (device path, baud, ...)
  kIo,               ///< a system call on the device failed
  kDisconnected,     ///< the device went away (the board's end closed, USB unplugged)
  kTimeout,          ///< no measurement within two control periods (or no handshake answer)
  kProtocol,         ///< the peer speaks the protocol wrongly (e.g. unexpected answer)
  kVersionMismatch,  ///< the board speaks another protocol version
  kBoardFault,       ///< the board reported a fault it cannot recover from
  kSolver,           ///< the simulation could not advance
};
const char* backend_error_name(BackendError e) noexcept;

/// What the sensors say.
struct Measurement {
  double t = 0;               ///< plant time [s]: the simulation's, or the board's clock since activation
  std::int64_t stamp_ns = 0;  ///< host CLOCK_MONOTONIC instant this measurement stands for (the backend's stamp)
  Vector6 x = Vector6::Zero();  ///< (φ0, φ1, φ2, ω0, ω1, ω2)
  /// When the backend's next measurement is due, on the same clock (0: stamp_ns + one period).
  /// A backend with its own timer knows: a measurement read late does not move its next tick.
  std::int64_t next_due_ns = 0;
};

struct BackendSetup {
  Vector6 x0 = Vector6::Zero();  ///< a simulation starts here; hardware is wherever it is
  std::int64_t period_ns = 1000000;
  double u0 = 24.0;              ///< the voltage bound (6): a backend never applies more
  bool lockstep = false;         ///< simulation only: plant time advances one period per read()
};

class PlantBackend {
 public:
  virtual ~PlantBackend() = default;
  /// "simulated", "serial", ... (the summary's `backend`).
  virtual const char* name() const noexcept = 0;

  // Lifecycle (off the loop path: may allocate and block).
  /// Opens the device and checks the peer (handshake); a simulation sets its initial state.
  virtual BackendError configure(const BackendSetup& setup) = 0;
  /// Measurements start to flow and writes apply; the first read() returns at once.
  virtual BackendError activate() = 0;
  /// Motor off, streams stopped; may be called in any state, also after an error.
  virtual void deactivate() noexcept = 0;

  // The loop path.
  /// Waits for the next measurement (the backend paces the loop: the simulation on its
  /// timer, a board by its sensor frames) and returns it.
  virtual BackendError read(Measurement& m) noexcept = 0;
  /// Applies voltage u (already |u| ≤ u0) from now on; once per control period.
  virtual BackendError write(double u) noexcept = 0;
  /// The safe state, now: 0 V, motor driver disabled where the hardware can.
  virtual void safe_state() noexcept = 0;

  /// The last error, in words (a fixed buffer; valid until the next call).
  virtual const char* error_detail() const noexcept = 0;
  /// The backend's counters for the run summary (after the run).
  virtual nlohmann::json summary() const = 0;
};

}  // namespace segway::plant
