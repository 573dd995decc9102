#pragma once
/// @file
/// The supervisor's DDS side: watches the state and command topics, computes the
/// controllability margin of every state, and publishes SafetyStatus periodically and on
/// every mode change.

#include <cstdint>
#include <array>
#include <memory>
#include <optional>
#include <string>

#include "analysis/controllability.h"
#include "analysis/envelope.h"
#include "config/config.h"
#include "control/rider_envelope.h"
#include "dds/participant.h"
#include "logging/logging.h"
#include "rt/seqlock.h"
#include "safety_monitor.h"
#include "segway.h"
#include "service/outcome.h"
#include "service/runtime.h"

namespace segway::supervisor {

class SupervisorNode {
 public:
  /// @param region  the null-controllable region of the config's model (one or two unstable
  ///        modes); none: the margin is not monitored.
  SupervisorNode(const config::SegwayConfig& cfg, std::optional<ControllabilityRegion> region, logging::EventLog& events);
  ~SupervisorNode();
  SupervisorNode(const SupervisorNode&) = delete;  // owns DDS entities
  SupervisorNode& operator=(const SupervisorNode&) = delete;

  /// Publishes status every status period until a stop signal; SIGUSR1 resets the latch.
  void run();
  std::string summary_json() const;
  /// safe_stop when it latched SAFE_STOP during the run, no_peer when it never saw a plant
  /// state, served otherwise.
  service::RunResult result() const;

 private:
  class StateListener;
  class CommandListener;
  struct StateView;
  struct CommandView;
  /// observe -> decide (SafetyMonitor::update) -> report, once a status period.
  Observation observe(const StateView& sv, const CommandView& cv);
  void report_peers(const Observation& o, std::uint64_t plant_digest);
  void report_mode(Mode m, Mode& previous, std::string& previous_kind, const Observation& o);
  void publish(const Observation& o, const StateView& sv, const CommandView& cv);

  const config::SegwayConfig cfg_;
  const std::optional<ControllabilityRegion> region_;
  logging::EventLog& events_;
  SafetyMonitor monitor_;
  const SegwayModel model_;  ///< for the nonlinear envelope
  const std::uint64_t epoch_;  ///< random per start, so a plant can tell a restarted supervisor

  static constexpr std::size_t kMaxControllers = 8;
  /// What the state listener saw, as one value: the listener thread writes it after every
  /// sample, the status loop and the summary read a consistent copy (a SeqLock: neither side
  /// blocks or allocates).
  struct StateView {
    bool any = false;
    std::int64_t first_ns = 0, last_ns = 0;
    std::uint64_t states = 0, last_seq = 0;
    double margin = 0, max_margin = 0, abs_phi_max = 0;
    std::array<double, 6> x{};     ///< the newest state, for the nonlinear envelope
    bool backend_fault = false;    ///< a state of this plant run was flagged STATE_BACKEND_FAULT
    std::uint32_t in_command = 0;  ///< PlantState.controller_id of the newest state
    std::uint64_t plant_digest = 0;  ///< of the newest state (0: not announced)
    std::uint64_t non_finite = 0, backwards = 0, restarts = 0;
  };
  /// The same of the command listener's.
  struct CommandView {
    bool any = false;  ///< a valid command from a listed controller
    std::int64_t last_ns = 0;
    std::uint64_t commands = 0, bad = 0, unlisted = 0;
    std::uint32_t unlisted_id = 0;
    std::uint64_t excess = 0, excess_seq = 0;  ///< states answered more often than controllers configured
    int excess_count = 0;
    std::array<std::int64_t, kMaxControllers> controller_last_ns{};  ///< by loop.controllers slot
    std::array<std::uint64_t, kMaxControllers> controller_digest{};  ///< newest command's, by slot
    std::array<std::uint8_t, kMaxControllers> rider_status{};        ///< newest command's RIDER_*, by slot
    std::array<double, kMaxControllers> rider_kg{};                  ///< and its rider_estimate_kg
  };
  rt::SeqLock<StateView> state_view_;
  rt::SeqLock<CommandView> command_view_;
  const std::uint64_t digest_;  ///< config::model_digest of this supervisor's config
  int controller_slot(std::uint32_t id) const noexcept;

  // The nonlinear envelope beyond the strip (analysis/envelope.h), run by the status loop.
  std::optional<RecoveryEnvelope> envelope_;  ///< the model and its uncertainty corners (with a region)
  std::uint64_t recovery_checks_ = 0, recovered_beyond_strip_ = 0;
  /// With controller.rider.online: the envelope of the rider the controller in command
  /// estimates (control/rider_envelope.h), used once its estimate has converged.
  std::optional<RiderEnvelope> rider_envelope_;
  std::uint64_t rider_judged_ = 0, rider_recovery_checks_ = 0;
  double rider_max_margin_ = 0;
  bool pair_full_ = false;          ///< status loop: every configured controller answering
  bool plant_digest_reported_ = false;         ///< status loop: a config_mismatch event is out
  std::uint32_t controller_digest_reported_ = 0;
  std::uint64_t standby_lost_ = 0;  ///< times the pair lost a member

  std::uint64_t mode_changes_ = 0;
  double mode_seconds_[3] = {0, 0, 0};  ///< time spent in RUN, DEGRADED, SAFE_STOP while states flowed
  std::uint64_t statuses_ = 0;
  std::string safe_stop_reason_;
  msg::SafetyStatus status_{};

  std::unique_ptr<dds::CountingWriterListener> safety_listener_;
  std::unique_ptr<StateListener> state_listener_;
  std::unique_ptr<CommandListener> command_listener_;
  std::unique_ptr<service::LoopEndpoints> endpoints_;
  dds::fdds::DataWriter* safety_writer_ = nullptr;
};

}  // namespace segway::supervisor
