#pragma once
/// @file
/// How a run ended, in one vocabulary every service's summary and exit code share.
///
/// Every summary (plant.json, controller.json, supervisor.json) carries the same
/// fields, written by write_common_fields(): `process`, `outcome` (one of the names below),
/// `reason` (why, in words; empty only for `stabilized` and `served`), `exit_code` (what the
/// process returns: exit_code(outcome)), `config_digest`, `events_dropped`, `cpu_seconds`.
/// A summary never states a result that was not observed: a loop that never ran has
/// `outcome` no_peer, stopped or an error, and its measured fields are null, not 0.

#include <cstdint>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

namespace segway::service {

enum class Outcome {
  kStabilized,    ///< plant: the loop ran for the requested time (or until a requested stop) and its end state is upright and at rest
  kUnsettled,     ///< plant: the loop ran to its end and did not fall, but its end state is not upright and at rest
  kFell,          ///< plant: a link passed horizontal while the controller had the motor (a fall after the
                  ///< supervisor's SAFE_STOP is kSafeStop, with the summary's fell true)
  kSafeStop,      ///< the supervisor's SAFE_STOP was latched (the plant applied 0 V; the supervisor decided it)
  kServed,        ///< controller, supervisor: saw the plant's states and did their part until asked to stop
  kNoPeer,        ///< the peers a run needs never appeared (the plant's match timeout; no state ever seen)
  kStopped,       ///< asked to stop (SIGINT/SIGTERM) before the loop started: nothing was measured
  kConfigError,   ///< a configuration or argument refused (also a setting the backend cannot use)
  kBackendFault,  ///< the plant's backend failed (device lost, board refused, solver)
  kError,         ///< anything else that stopped the run (no lockstep answer, DDS entities refused, ...)
};

/// Exit codes of every executable.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;  ///< bad arguments or configuration
inline constexpr int kExitBackendFault = 3;  ///< the plant backend failed (device lost, board refused, solver)
inline constexpr int kExitFell = 4;          ///< the plant's loop ran and a link passed horizontal

/// An outcome, its summary spelling and the exit code of a process whose run ended so.
struct OutcomeInfo {
  Outcome outcome;
  const char* name;
  int exit_code;
  constexpr operator Outcome() const noexcept { return outcome; }
};

/// Every outcome, once: outcome_name() and exit_code() read it.
inline constexpr OutcomeInfo kAllOutcomes[] = {
    {Outcome::kStabilized, "stabilized", kExitOk},                {Outcome::kUnsettled, "unsettled", kExitOk},
    {Outcome::kFell, "fell", kExitFell},                          {Outcome::kSafeStop, "safe_stop", kExitOk},
    {Outcome::kServed, "served", kExitOk},                        {Outcome::kNoPeer, "no_peer", kExitFailure},
    {Outcome::kStopped, "stopped", kExitOk},                      {Outcome::kConfigError, "config_error", kExitUsage},
    {Outcome::kBackendFault, "backend_fault", kExitBackendFault}, {Outcome::kError, "error", kExitFailure},
};

/// The summary's spelling: "stabilized", "unsettled", "fell", "safe_stop", "served",
/// "no_peer", "stopped", "config_error", "backend_fault", "error".
const char* outcome_name(Outcome o) noexcept;

/// The exit code of a process whose run ended so: 0 for stabilized, unsettled, safe_stop,
/// served and stopped (the run ended as asked; the summary's outcome says how); 1 no_peer
/// and error; 2 config_error; 3 backend_fault; 4 fell.
int exit_code(Outcome o) noexcept;

/// How a run ended and why.
struct RunResult {
  Outcome outcome = Outcome::kError;
  std::string reason = "the run did not report how it ended";
};

/// The fields every summary shares (see the file comment), set on j.
void write_common_fields(nlohmann::json& j, std::string_view process, const RunResult& result,
                         const std::string& config_digest_hex, std::uint64_t events_dropped);

/// The summary of a service that stopped before it could measure anything (an exception
/// before or during its run): the common fields only, as JSON text.
std::string failure_summary(std::string_view process, const RunResult& result);

}  // namespace segway::service
