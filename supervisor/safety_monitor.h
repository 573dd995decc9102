#pragma once
/// @file
/// The supervisor's decision, apart from DDS: from what was observed (state age and margin,
/// command age, deadline misses) to RUN / DEGRADED / SAFE_STOP. SAFE_STOP latches until reset.

#include <cstdint>
#include <string>

#include "config/config.h"

namespace segway::supervisor {

enum class Mode : std::uint8_t { kRun = 0, kDegraded = 1, kSafeStop = 2 };
const char* mode_name(Mode m);

/// VoltageCommand.rider_status values the decision reads (RIDER_* of idl/segway.idl).
inline constexpr std::uint8_t kRiderConverging = 1, kRiderConverged = 2, kRiderOutOfRange = 3;

/// What the listeners saw, sampled by the status loop.
struct Observation {
  std::int64_t now_ns = 0;
  bool any_state = false;
  std::int64_t last_state_ns = 0;
  double margin = 0;          ///< controllability margin of the last state (NaN: no strip)
  /// The rider whose region that margin is of (the estimated rider's grid point); 0: the
  /// configured model's.
  double margin_rider_kg = 0;
  /// Beyond the strip: whether full voltage brings that state back on the nonlinear model
  /// (recovers_under_full_voltage). Ignored inside the strip.
  bool recovering = false;
  double abs_phi_max = 0;     ///< max(|φ1|, |φ2|) of the last state [rad]
  bool any_command = false;
  std::int64_t last_command_ns = 0;
  std::int64_t first_state_ns = 0;
  std::uint64_t deadline_misses = 0;  ///< total over the watched topics
  int controllers_configured = 1;     ///< loop.controllers
  int controllers_alive = 0;          ///< of them, answering states now
  std::uint32_t silent_controller = 0;  ///< the first configured one that is not
  std::uint64_t unlisted_commands = 0;  ///< commands from ids loop.controllers does not list
  std::uint32_t unlisted_controller = 0;
  /// States answered more often than loop.controllers has controllers (a second writer
  /// with a listed id: an echoing outsider, or a controller started twice).
  std::uint64_t excess_answers = 0;
  std::uint64_t excess_state_seq = 0;  ///< the latest such state
  int excess_count = 0;                ///< how many answers it had
  /// A service announced another model/loop config digest than the supervisor's own (0: none):
  /// the plant, or the first configured controller that did, while it does.
  bool plant_digest_differs = false;
  std::uint32_t controller_digest_differs = 0;
  /// The plant flagged a state STATE_BACKEND_FAULT: it can no longer measure or drive.
  bool plant_backend_fault = false;
  /// The controller in command's rider estimate (VoltageCommand.rider_status, RIDER_*; 0: not
  /// estimated) and its value [kg].
  std::uint8_t rider_status = 0;
  double rider_kg = 0;
};

class SafetyMonitor {
 public:
  SafetyMonitor(const config::SupervisorConfig& cfg, std::int64_t period_ns)
      : cfg_(cfg), period_ns_(period_ns) {}

  /// Updates and returns the mode; reason() says why.
  Mode update(const Observation& o);
  /// Operator reset: clears the latch (the next update() decides afresh).
  void reset() {
    latched_ = false;
    ++reset_count_;
  }
  Mode mode() const { return mode_; }
  const std::string& reason() const { return reason_; }
  std::uint64_t reset_count() const { return reset_count_; }

 private:
  config::SupervisorConfig cfg_;
  std::int64_t period_ns_;
  Mode mode_ = Mode::kDegraded;
  bool latched_ = false;
  std::string reason_ = "waiting for the plant";
  std::uint64_t reset_count_ = 0;
  std::uint64_t last_misses_ = 0;
  std::int64_t degraded_until_ns_ = 0;
  std::uint64_t last_unlisted_ = 0;
  std::int64_t unlisted_until_ns_ = 0;
  std::uint64_t last_excess_ = 0;
  std::int64_t excess_until_ns_ = 0;
};

}  // namespace segway::supervisor
