#pragma once
/// @file
/// The plant's command rules (idl/README.md) and the arbitration of a hot-standby pair, as
/// one pure class: no DDS, no logging, no allocation after construction. The command
/// listener hands each sample over and acts on the verdict; a hardware plant program reuses
/// the same class. Unit-tested without DDS (tests/unit/test_command_gate.cpp).

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

namespace segway::plant {

/// What the gate did with a command, in the order the rules are checked.
enum class Verdict : std::uint8_t {
  kApplied,            ///< valid, from the controller in command: the plant applies it
  kStandby,            ///< valid, from a controller that is not in command: counted, not applied
  kNonFinite,          ///< rule 1
  kOutOfRange,         ///< rule 2: |u| > loop.max_command_v
  kUnknownController,  ///< rule 3: controller_id not in loop.controllers
  kConfigMismatch,     ///< rule 3b: the controller announced another model/loop config digest
  kUnknownState,       ///< rule 4: the echo does not match a state this plant published
  kStale,              ///< rule 5: older than loop.command_timeout_us on arrival
  kOutOfOrder,         ///< rule 6: answers an older state than this controller's last valid one
};
inline constexpr int kVerdictCount = 9;
const char* verdict_name(Verdict v);

/// A command as it arrived.
struct CommandSample {
  double voltage = 0;
  std::uint64_t state_seq = 0;
  std::int64_t state_stamp_ns = 0;
  std::uint32_t controller_id = 0;
  std::uint64_t config_digest = 0;  ///< the controller's (0: not announced, not checked)
};

/// The stamps of the states the plant published, by seq modulo a ring: written by the loop
/// thread, read by the gate on a DDS thread (atomics, no lock).
class PublishedStates {
 public:
  static constexpr std::size_t kRing = 1024;
  PublishedStates();
  void published(std::uint64_t seq, std::int64_t stamp_ns) noexcept;
  /// True when seq is one of the last kRing states published with exactly this stamp.
  bool matches(std::uint64_t seq, std::int64_t stamp_ns) const noexcept;

 private:
  std::unique_ptr<std::atomic<std::int64_t>[]> stamps_;
  std::atomic<std::uint64_t> newest_{0};
  std::atomic<bool> any_{false};
};

struct GateConfig {
  double max_command_v = 1000.0;     ///< rule 2 [V]
  std::int64_t timeout_ns = 3000000; ///< rule 5
  bool lockstep = false;             ///< lockstep: no stale rule (plant time is not wall time)
  /// Controller ids by priority, the primary first (loop.controllers). Empty: any id, one controller.
  std::vector<std::uint32_t> controllers;
  /// After a failover, a controller of higher priority than the one in command takes command
  /// back once it has answered this many consecutive states (loop.failback_states): no
  /// flapping. At start-up (no failover yet) priority decides at once.
  std::uint32_t failback_states = 500;
  /// This plant's model and loop config digest (config::model_digest); a command announcing
  /// another one is rejected (rule 3b). 0: not checked.
  std::uint64_t config_digest = 0;
};

/// Why command changed hands.
enum class SwitchWhy : std::uint8_t {
  kStart,     ///< the first answer of the run
  kPriority,  ///< at start-up (no failover yet) a higher-priority controller takes command at once
  kFailover,  ///< the one in command had not answered the state before this one
  kFailback,  ///< a higher-priority controller answered failback_states states in a row
};
const char* switch_why_name(SwitchWhy w);

/// A change of the controller in command, for the `controller_switch` event.
struct ControllerSwitch {
  std::uint32_t from = 0, to = 0;     ///< 0: none before
  std::uint64_t state_seq = 0;        ///< the state whose answer is the first applied from `to`
  std::int64_t gap_ns = 0;            ///< since the last command applied from `from`
  double voltage_before = 0, voltage_after = 0;
  SwitchWhy why = SwitchWhy::kStart;
};

class CommandGate {
 public:
  static constexpr std::size_t kMaxControllers = 8;

  /// @throws std::invalid_argument on more than kMaxControllers ids, a repeated id or id 0.
  CommandGate(const GateConfig& cfg, const PublishedStates& states);

  /// Checks the rules and arbitrates. `sw` is filled (and true returned through *switched)
  /// when this command changes the controller in command. One thread only.
  Verdict offer(const CommandSample& c, std::int64_t now_ns, ControllerSwitch* sw = nullptr) noexcept;

  /// The controller whose commands are applied (0: none yet). Any thread.
  std::uint32_t in_command() const noexcept { return in_command_.load(std::memory_order_relaxed); }
  /// Commands per verdict, and applied ones per controller slot (any thread).
  std::uint64_t count(Verdict v) const noexcept { return counts_[static_cast<int>(v)].load(std::memory_order_relaxed); }
  std::uint64_t received() const noexcept { return received_.load(std::memory_order_relaxed); }
  std::uint64_t switches() const noexcept { return switches_.load(std::memory_order_relaxed); }
  /// (id, applied count) of every controller seen, in priority order; after the run.
  std::vector<std::pair<std::uint32_t, std::uint64_t>> applied_by_controller() const;

 private:
  struct Slot {
    std::uint32_t id = 0;
    bool seen = false;
    std::uint64_t last_seq = 0;       ///< newest state this controller validly answered
    std::uint32_t streak = 0;         ///< consecutive states answered
    std::int64_t last_arrival_ns = 0;
    double last_voltage = 0;
    std::atomic<std::uint64_t> applied{0};
  };
  /// The slot of id, adding it in arrival order when any id is allowed; nullptr when refused.
  Slot* slot_of(std::uint32_t id) noexcept;
  Verdict count_and_return(Verdict v) noexcept;

  const GateConfig cfg_;
  const PublishedStates& states_;
  std::array<Slot, kMaxControllers> slots_;
  std::size_t n_slots_ = 0;
  bool open_ = false;                 ///< no configured list: any id, added as seen
  int in_command_slot_ = -1;
  bool taken_at_start_ = false;       ///< in command since start-up, not through a failover
  std::atomic<std::uint32_t> in_command_{0};
  std::array<std::atomic<std::uint64_t>, kVerdictCount> counts_{};
  std::atomic<std::uint64_t> received_{0}, switches_{0};
};

}  // namespace segway::plant
