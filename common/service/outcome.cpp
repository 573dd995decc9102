#include "service/outcome.h"

#include <nlohmann/json.hpp>

#include "service/service.h"

namespace segway::service {

namespace {
/// o's row of kAllOutcomes (kError's for a value outside the enum).
const OutcomeInfo& info(Outcome o) noexcept {
  for (const OutcomeInfo& i : kAllOutcomes)
    if (i.outcome == o) return i;
  return kAllOutcomes[std::size(kAllOutcomes) - 1];
}
}  // namespace

const char* outcome_name(Outcome o) noexcept { return info(o).name; }

int exit_code(Outcome o) noexcept { return info(o).exit_code; }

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
