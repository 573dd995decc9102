#pragma once
/// @file
/// What the fault tests share: the timing switch for sanitizer builds, the upright check and
/// the fault-table row (deploy/faults.sh collects the rows into faults.json).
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

#include "timed.h"

namespace segway::test {
using nlohmann::json;

// Near upright (φ1 = 1°), so that the tilt a fault adds is not hidden in the Fig. 4 transient.
inline const std::vector<std::string> kNearUpright = {"simulation.initial_state.phi1_deg=1", "simulation.initial_state.phi2_deg=0",
                                               "simulation.initial_state.omega0=0"};
inline const std::vector<std::string> kPair = {"loop.controllers=[1, 2]", kNearUpright[0], kNearUpright[1], kNearUpright[2]};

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
