#pragma once
/// @file
/// The plant's DDS side: publishes PlantState every control period, takes VoltageCommand and
/// SafetyStatus, and drives a PlantBackend. The loop thread never allocates, locks or logs:
/// commands arrive through a seqlock, telemetry leaves through a lock-free ring.

#include <cmath>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "config/config.h"
#include "dds/participant.h"
#include "logging/logging.h"
#include "command_gate.h"
#include "safe_stop_latch.h"
#include "plant_backend.h"
#include "rt/latency_histogram.h"
#include "rt/seqlock.h"
#include "rt/wakeup.h"
#include "rt/spsc_ring.h"
#include "segway.h"
#include "service/outcome.h"
#include "service/runtime.h"

namespace segway::plant {

struct PlantOptions {
  bool lockstep = false;          ///< wait for each answer; plant time runs as fast as the loop
  double duration = 0;            ///< plant time to run [s]; 0: until SIGINT/SIGTERM
  int lockstep_timeout_ms = 5000; ///< lockstep: give up when a state gets no answer this long
  int match_timeout_ms = 30000;   ///< wait this long for the peers named below
  bool wait_for_controller = true;
  bool wait_for_supervisor = false;
  std::string telemetry_file;     ///< CSV, written by a background thread
  int rt_priority = 0;            ///< SCHED_FIFO priority of the loop thread (0: normal)
  int cpu = -1;                   ///< pin the loop thread to this CPU (-1: any)
};

/// A command that passed validation, as the loop sees it.
struct AcceptedCommand {
  double voltage = 0;
  std::int64_t arrival_ns = 0;   ///< plant monotonic clock
  std::uint64_t state_seq = 0;
  std::int64_t state_stamp_ns = 0;
  std::uint32_t controller_id = 0;
};

/// One telemetry row per control period.
struct TelemetryRow {
  double t;
  double x[6];
  double u;
  double rtt_us;  ///< NaN when no new command was applied this period
  std::uint32_t flags;
};

class PlantNode {
 public:
  /// @throws std::runtime_error when the DDS entities cannot be created.
  PlantNode(const config::SegwayConfig& cfg, PlantBackend& backend, const PlantOptions& options,
            logging::EventLog& events);
  ~PlantNode();
  PlantNode(const PlantNode&) = delete;  // owns DDS entities and a writer thread
  PlantNode& operator=(const PlantNode&) = delete;

  /// Runs until the duration, a stop signal or a fault. Returns the exit code, which is
  /// service::exit_code(result().outcome).
  int run();
  /// How the run ended and why (after run()).
  const service::RunResult& result() const noexcept { return result_; }
  /// The run's summary as JSON text (after run()): the common fields (service/outcome.h),
  /// then the plant's. Fields measured by the loop are null when the loop never ran.
  std::string summary_json() const;
  /// The kernel id of the thread that last delivered commands to the gate (0: none yet): the
  /// command half of the control path, for the allocation tests.
  int command_thread_tid() const noexcept;

 private:
  class CommandListener;
  class SafetyListener;

  /// After a backend fault: the flagged last state is written again this many times, a period
  /// apart, and the writer is kept this long before it is deleted (see run()).
  static constexpr int kFaultStateRepeats = 3;
  static constexpr int kFaultLingerMs = 20;

  bool wait_for_peers();
  /// The outcome of a loop that ran to its end (the duration or a stop request): fell,
  /// safe_stop, stabilized or unsettled, from the end state and what happened on the way.
  service::RunResult loop_result() const;
  /// `rtt_us`: the round trip of the command applied since the previous state (NaN: none new).
  void publish(std::uint64_t seq, const Measurement& m, double u, std::uint32_t flags, double rtt_us = NAN);
  int run_real_time();
  int run_lockstep();
  void record(const Measurement& m, double u, double rtt_us, std::uint32_t flags);
  /// The bound (6): |u| ≤ u0, flagged STATE_VOLTAGE_SATURATED when it clamps.
  double clamp_to_bound(double u, std::uint32_t& flags) noexcept;
  /// Applies an accepted command: the bound, the backend write, the round trip for telemetry.
  void write_command(const AcceptedCommand& c, double& u, std::uint32_t& flags, double& rtt_us,
                     BackendError& err) noexcept;
  /// The loop's exit code: kExitOk; or after a backend error the safe state, one last state
  /// flagged STATE_BACKEND_FAULT, a `backend_fault` event (lock-free) and kExitBackendFault
  /// (run() repeats that state, reports and exits).
  int end_loop(BackendError err, std::uint64_t seq, const Measurement& m, std::uint32_t flags) noexcept;
  /// A backend that cannot configure or activate: event, message, exit code.
  int refuse_backend(const char* stage, BackendError err);
  void telemetry_writer();

  const config::SegwayConfig cfg_;
  PlantBackend& backend_;
  const PlantOptions options_;
  logging::EventLog& events_;
  const double period_;
  const std::int64_t period_ns_;

  // Shared with the listeners.
  const std::uint64_t epoch_;  ///< random per start: PlantState.plant_epoch
  const std::uint64_t digest_;  ///< config::model_digest: PlantState.config_digest, and the gate's rule 3b
  PublishedStates published_;  ///< written by the loop, read by the gate
  CommandGate gate_;           ///< the command rules and the controller arbitration (listener thread)
  rt::SeqLock<AcceptedCommand> command_slot_;
  rt::LatencyHistogram rtt_;
  // Where the round trip goes (one host: the controller's stamps are on this clock too):
  // state stamp → controller read → command written → command at the plant → voltage applied.
  rt::LatencyHistogram stage_to_controller_{20000}, stage_controller_{20000}, stage_to_plant_{20000};
  rt::LatencyHistogram stage_publish_{20000}, stage_apply_{20000};  // loop thread
  rt::LatencyHistogram wakeup_late_{20000};  // loop thread: |measurement interval − period|
  SafeStopLatch latch_;        ///< SAFE_STOP from the supervisor (safety listener → loop)
  rt::Wakeup wakeup_;          ///< the listeners wake the loop on an applied command or a latch

  // Loop statistics (loop thread only, read after the run).
  std::uint64_t states_published_ = 0;
  std::uint64_t stale_periods_ = 0;
  std::uint64_t answered_periods_ = 0, held_periods_ = 0, safe_stop_periods_ = 0, periods_decided_ = 0;
  std::uint64_t late_commands_ = 0;  ///< answers to an older state, written at a period's deadline
  std::uint64_t saturated_periods_ = 0;
  std::uint64_t backend_faults_ = 0;
  std::uint64_t overruns_ = 0;
  double max_abs_phi1_ = 0, max_abs_phi2_ = 0;
  Measurement last_{};
  bool fell_ = false;
  bool fell_under_safe_stop_ = false;  ///< the first fall came while SAFE_STOP was latched
  BackendError fault_ = BackendError::kNone;
  char fault_detail_[160] = "";
  double wall_seconds_ = 0;
  bool loop_ran_ = false;       ///< at least one state was measured and published
  service::RunResult result_;   ///< set by run()

  // Telemetry hand-off.
  rt::SpscRing<TelemetryRow> telemetry_;
  std::atomic<bool> telemetry_done_{false};
  std::thread telemetry_thread_;

  // DDS (declared last: destroyed first, so no listener outlives what it touches).
  msg::PlantState state_sample_{};
  std::unique_ptr<dds::CountingWriterListener> state_listener_;
  std::unique_ptr<CommandListener> command_listener_;
  std::unique_ptr<SafetyListener> safety_listener_;
  std::unique_ptr<service::LoopEndpoints> endpoints_;
  dds::fdds::DataWriter* state_writer_ = nullptr;
  dds::fdds::DataReader* command_reader_ = nullptr;
  dds::fdds::DataReader* safety_reader_ = nullptr;
};

}  // namespace segway::plant
