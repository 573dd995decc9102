#pragma once
/// @file
/// The controller's DDS side: on every PlantState, the configured law from common/ computes
/// the voltage and the command is written at once, without allocating. The control path runs
/// on a thread the controller owns, woken by a WaitSet on the state reader (real-time
/// priority, affinity and locked memory are its own), or, with controller.dispatch: listener,
/// on Fast DDS's receive thread.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <thread>

#include <fastdds/dds/core/condition/GuardCondition.hpp>

#include "config/config.h"
#include "control/control_law.h"
#include "control/excitation.h"
#include "control/rider.h"
#include "dds/participant.h"
#include "drive_input.h"
#include "logging/logging.h"
#include "rt/thread.h"
#include "segway.h"
#include "segwayPubSubTypes.h"
#include "service/outcome.h"
#include "service/runtime.h"

namespace segway::controller {

/// Which thread runs the law (controller.dispatch).
enum class Dispatch : std::uint8_t {
  kListener,  ///< the Fast DDS thread that delivers the states (the faster)
  kWaitSet,   ///< the controller's own thread, woken by a WaitSet
};

/// "listener" or "waitset", as in the config and the summary.
constexpr const char* dispatch_name(Dispatch d) { return d == Dispatch::kWaitSet ? "waitset" : "listener"; }

/// The config's controller.dispatch (validated there: listener | waitset).
constexpr Dispatch parse_dispatch(std::string_view s) { return s == "waitset" ? Dispatch::kWaitSet : Dispatch::kListener; }

struct ControllerOptions {
  std::uint32_t controller_id = 1;
  std::int32_t ownership_strength = -1;  ///< -1: as in the XML profile
  std::int64_t process_start_ns = 0;     ///< monotonic time main() began: the first_command event says how long the start took
  Dispatch dispatch = Dispatch::kListener;  ///< controller.dispatch
  /// SCHED_FIFO priority of the thread that runs the law (0: left as it is): the controller's
  /// own thread (waitset), or the Fast DDS thread that delivers the states (listener), which
  /// the controller adopts when it first runs the law on it.
  int rt_priority = 0;
  int cpu = -1;                          ///< CPU of the thread that runs the law (-1: any)
  bool lock_memory = true;               ///< mlockall with rt_priority (off for tests sharing a process)
  std::int64_t spin_ns = 0;              ///< poll this long either side of the next state's due time (waitset; 0: block)
  std::int64_t period_ns = 1000000;      ///< loop.period_us: when the next state is due
  /// controller.rider.online: the rider estimated and the law scheduled for it (the law
  /// passed to the node is then not used for states). Owned by the caller; nullptr: off.
  RiderOnline* rider = nullptr;
  /// Driving (segway/setpoint): the law passed to the node is then the unsaturated one, and the
  /// command u = u* + law(x − x_r), saturated when `saturate`. Owned by the caller; nullptr: the
  /// law as given, no setpoint reader.
  DriveInput* drive = nullptr;
  double u0 = 24.0;       ///< with drive: the bound
  bool saturate = true;   ///< with drive: controller.saturate
  /// --excite: a known voltage added to the law's for identification (control/excitation.h).
  /// Owned by the caller; nullptr: none.
  Excitation* excite = nullptr;
};

/// The part of a control step that is not DDS: validate the state, compute, fill the command.
/// Pure and allocation-free, so a test can prove the control path allocates nothing.
class ControlStep {
 public:
  /// config_digest: config::model_digest of this controller's config, announced in every
  /// command (0: not announced).
  /// drive: see ControllerOptions::drive (law then unsaturated; u0 and saturate apply).
  /// excite: see ControllerOptions::excite (added before the bound).
  ControlStep(const ControlLaw& law, std::uint32_t controller_id, std::uint64_t config_digest = 0,
              RiderOnline* rider = nullptr, DriveInput* drive = nullptr, double u0 = 24.0, bool saturate = true,
              Excitation* excite = nullptr)
      : law_(law), controller_id_(controller_id), config_digest_(config_digest), rider_(rider), drive_(drive), u0_(u0),
        saturate_(saturate), excite_(excite) {}
  /// False (and nothing written) when the state is not usable (non-finite).
  bool operator()(const msg::PlantState& state, msg::VoltageCommand& command) noexcept;

 private:
  const ControlLaw& law_;
  const std::uint32_t controller_id_;
  const std::uint64_t config_digest_;
  RiderOnline* const rider_;
  DriveInput* const drive_;
  const double u0_;
  const bool saturate_;
  Excitation* const excite_;
  std::uint64_t command_seq_ = 0;
  std::uint64_t epoch_ = 0;  ///< drive: the run of the previous state, and its plant time
  double t_prev_ = 0;
  bool have_prev_ = false;
};

struct ControllerCounters {
  std::atomic<std::uint64_t> states{0}, commands{0}, rejected_states{0}, write_failures{0}, lost_states{0},
      backwards_states{0}, plant_restarts{0}, plant_fault_states{0};
  /// Kernel id of the thread that runs the control path (the controller's own, or a Fast DDS
  /// receive thread in listener mode): for chrt -p, and for the allocation test.
  std::atomic<int> control_thread_tid{0};
  /// That thread's scheduling as the kernel reports it after the set-up (policy, priority, CPUs allowed).
  std::atomic<int> control_thread_policy{-1}, control_thread_priority{0}, control_thread_allowed_cpus{0};
  /// States whose plant announced another model/loop config digest (the plant rejects this
  /// controller's answers to them: config_mismatch), and the last such digest.
  std::atomic<std::uint64_t> plant_digest_mismatches{0}, plant_digest{0};
};

class ControllerNode {
 public:
  ControllerNode(const config::SegwayConfig& cfg, const ControlLaw& law, const ControllerOptions& options,
                 logging::EventLog& events);
  ~ControllerNode();
  ControllerNode(const ControllerNode&) = delete;  // owns DDS entities
  ControllerNode& operator=(const ControllerNode&) = delete;

  std::string summary_json() const;
  /// served when it received plant states, no_peer when it never did (its run stops only
  /// when it is asked to: the plant's summary says how the loop ended).
  service::RunResult result() const;
  const ControllerCounters& counters() const { return counters_; }
  /// What could not be set up for the thread that runs the law (SCHED_FIFO, affinity,
  /// mlockall); "" when all worked. In listener mode it is known once the first state came.
  std::string thread_setup_failures() const;

 private:
  void control_thread(const ControllerOptions& options);
  class StateListener;
  ControllerCounters counters_;
  logging::EventLog& events_;
  std::uint64_t digest_ = 0;  ///< config::model_digest of this controller's config
  const RiderOnline* rider_ = nullptr;  ///< read for the summary only (its atomics)
  const Excitation* excite_ = nullptr;  ///< likewise
  const DriveInput* drive_ = nullptr;   ///< read for the summary only (its atomics)
  class SetpointListener;
  std::unique_ptr<SetpointListener> setpoint_listener_;
  std::unique_ptr<dds::CountingWriterListener> command_listener_;
  std::unique_ptr<StateListener> state_listener_;
  std::unique_ptr<service::LoopEndpoints> endpoints_;
  dds::fdds::DataWriter* command_writer_ = nullptr;
  dds::fdds::DataReader* state_reader_ = nullptr;
  std::atomic<bool> stop_{false};
  dds::fdds::GuardCondition stop_guard_;  ///< wakes the WaitSet thread to stop
  std::atomic<bool> thread_ready_{false};
  std::atomic<std::uint64_t> spin_hits_{0}, spin_misses_{0};
  std::string setup_failures_;  ///< written by the control thread before thread_ready_ (or the constructor)
  /// The thread that runs the law, and in listener mode (set there) the real-time set-up the
  /// listener applies to the Fast DDS thread that delivers the states, with its failures.
  rt::FifoAdoption adoption_;
  const Dispatch dispatch_;     ///< which thread runs the law (options.dispatch)
  std::thread thread_;          ///< the control thread (waitset mode)
};

}  // namespace segway::controller
