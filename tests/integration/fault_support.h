#pragma once
/// @file
/// What the fault tests share: the timing switch for sanitizer builds, the upright check and
/// the fault-table row (tools/dev/faults.sh collects the rows into faults.json).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <optional>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "loop_fixture.h"
#include "timed.h"

namespace segway::test {
using nlohmann::json;

// Near upright (φ1 = 1°), so that the tilt a fault adds is not hidden in the Fig. 4 transient.
inline const std::vector<std::string> kNearUpright = initial_lean(1);
inline const std::vector<std::string> kPair = {"loop.controllers=[1, 2]", kNearUpright[0], kNearUpright[1], kNearUpright[2]};

/// Under a sanitizer the secured round trip does not fit the 1 ms period. Under TSan it was
/// 2.3 ms p50 (plain udp 0.32 ms; secured in the release build 0.50 ms), and 2.4-2.6 ms at a
/// 5 ms period too, so a per-message cost, not load: at 1 kHz a third of the commands came
/// stale, the plant applied 0 V for them, and the pendulum fell even from near upright (CI of
/// stop 23, three cases, twice each). There the secured loop runs at a period its round trip
/// fits (5 ms, stale after 15 ms), and every functional check is the same; the release build
/// runs the cases at 1 kHz.
inline std::vector<std::string> secured_pace(std::vector<std::string> sets) {
  if (!kTimed) sets.insert(sets.end(), {"loop.period_us=5000", "loop.deadline_us=7000", "loop.command_timeout_us=15000"});
  return sets;
}

inline void sleep_ms(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

/// Upright at the end: settled in the release build; under a sanitizer, where the slowed loop
/// overruns and settles later, at least never fallen.
inline void expect_upright(const json& plant_summary) {
  if (kTimed)
    EXPECT_TRUE(plant_summary["stabilized"].get<bool>()) << plant_summary.dump(2);
  else
    EXPECT_FALSE(plant_summary["fell"].get<bool>()) << plant_summary.dump(2);
}

/// One row of the fault table.
struct FaultRow {
  std::string fault;
  bool survived = false;
  double recovery_ms = NAN;
  double extra_tilt_deg = NAN;
  std::optional<long> unanswered_states;  ///< nullopt: not measured in this case (null in the table, not 0)
  json extra = json::object();
};

inline void report(const FaultRow& r) {
  json j = {{"fault", r.fault},
            {"survived", r.survived},
            {"recovery_ms", std::isfinite(r.recovery_ms) ? json(r.recovery_ms) : json(nullptr)},
            {"extra_tilt_deg", std::isfinite(r.extra_tilt_deg) ? json(r.extra_tilt_deg) : json(nullptr)},
            {"unanswered_states", r.unanswered_states ? json(*r.unanswered_states) : json(nullptr)}};
  for (const auto& [k, v] : r.extra.items()) j[k] = v;
  std::cout << "fault-table: " << j.dump() << "\n";
  if (const char* dir = std::getenv("SEGWAY_FAULTS_OUT")) {
    std::ofstream out(std::string(dir) + "/faults.jsonl", std::ios::app);
    out << j.dump() << "\n";
  }
}


}  // namespace segway::test
