#pragma once
/// @file
/// The supervisor's DDS side: watches the state and command topics, computes the
/// controllability margin of every state, and publishes SafetyStatus periodically and on
/// every mode change.

#include <atomic>
#include <cstdint>
#include <array>
#include <memory>
#include <optional>
#include <string>

#include "analysis/controllability.h"
#include "analysis/envelope.h"
#include "config/config.h"
#include "dds/participant.h"
#include "logging/logging.h"
#include "rt/seqlock.h"
#include "safety_monitor.h"
#include "segway.h"
#include "segwayPubSubTypes.h"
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
  void publish(const Observation& o);

  const config::SegwayConfig cfg_;
  const std::optional<ControllabilityRegion> region_;
  logging::EventLog& events_;
  SafetyMonitor monitor_;
  const SegwayModel model_;  ///< for the nonlinear envelope
  const std::uint64_t epoch_;  ///< random per start, so a plant can tell a restarted supervisor

  // Written by the listeners.
  std::atomic<bool> any_state_{false}, any_command_{false};
  std::atomic<std::int64_t> first_state_ns_{0}, last_state_ns_{0}, last_command_ns_{0};
  std::atomic<std::uint64_t> last_state_seq_{0}, states_{0}, commands_{0}, bad_commands_{0};
  std::atomic<double> margin_{0.0}, max_margin_{0.0}, abs_phi_max_{0.0};
  rt::SeqLock<std::array<double, 6>> last_state_;  ///< for the nonlinear envelope
  std::atomic<bool> plant_backend_fault_{false};  ///< a state flagged STATE_BACKEND_FAULT was seen
  std::atomic<std::uint32_t> in_command_{0};        ///< PlantState.controller_id of the newest state
  std::atomic<std::uint64_t> states_non_finite_{0}, states_backwards_{0}, plant_restarts_{0};
  static constexpr std::size_t kMaxControllers = 8;
  std::array<std::atomic<std::int64_t>, kMaxControllers> controller_last_ns_{};  ///< by loop.controllers slot
  const std::uint64_t digest_;  ///< config::model_digest of this supervisor's config
  std::atomic<std::uint64_t> plant_digest_{0};  ///< of the newest state (0: not announced)
  std::array<std::atomic<std::uint64_t>, kMaxControllers> controller_digest_{};  ///< newest command's, by slot
  std::atomic<std::uint64_t> unlisted_commands_{0};
  std::atomic<std::uint32_t> unlisted_id_{0};
  std::atomic<std::uint64_t> excess_answers_{0}, excess_state_seq_{0};
  std::atomic<int> excess_count_{0};
  int controller_slot(std::uint32_t id) const noexcept;

  // The nonlinear envelope beyond the strip (analysis/envelope.h), run by the status loop.
  std::optional<RecoveryEnvelope> envelope_;  ///< the model and its uncertainty corners (with a region)
  std::uint64_t recovery_checks_ = 0, recovered_beyond_strip_ = 0;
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
