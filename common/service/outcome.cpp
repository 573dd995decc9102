#include "service/outcome.h"

#include <nlohmann/json.hpp>

#include "service/service.h"

namespace segway::service {

const char* outcome_name(Outcome o) noexcept {
  switch (o) {
    case Outcome::kStabilized: return "stabilized";
    case Outcome::kUnsettled: return "unsettled";
    case Outcome::kFell: return "fell";
    case Outcome::kSafeStop: return "safe_stop";
    case Outcome::kServed: return "served";
    case Outcome::kNoPeer: return "no_peer";
    case Outcome::kStopped: return "stopped";
    case Outcome::kConfigError: return "config_error";
    case Outcome::kBackendFault: return "backend_fault";
    case Outcome::kError: return "error";
  }
  return "error";
}

int exit_code(Outcome o) noexcept {
  switch (o) {
    case Outcome::kStabilized:
    case Outcome::kUnsettled:
    case Outcome::kSafeStop:
    case Outcome::kServed:
    case Outcome::kStopped: return kExitOk;
    case Outcome::kNoPeer:
    case Outcome::kError: return kExitFailure;
    case Outcome::kConfigError: return kExitUsage;
    case Outcome::kBackendFault: return kExitBackendFault;
    case Outcome::kFell: return kExitFell;
  }
  return kExitFailure;
}

void write_common_fields(nlohmann::json& j, std::string_view process, const RunResult& result,
                         const std::string& config_digest_hex, std::uint64_t events_dropped) {
  j["process"] = std::string(process);
  j["outcome"] = outcome_name(result.outcome);
  j["reason"] = result.reason;
  j["exit_code"] = exit_code(result.outcome);
  j["config_digest"] = config_digest_hex.empty() ? nlohmann::json(nullptr) : nlohmann::json(config_digest_hex);
  j["events_dropped"] = events_dropped;
  j["cpu_seconds"] = process_cpu_seconds();
}

std::string failure_summary(std::string_view process, const RunResult& result) {
  nlohmann::json j;
  write_common_fields(j, process, result, "", 0);
  return j.dump(2) + "\n";
}

}  // namespace segway::service
