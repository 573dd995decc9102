#pragma once
/// @file
/// What the identification cases share (test_identify_loop.cpp, test_serial.cpp): the plant
/// they set, the excited controller, segway-analysis identify on the run and its check.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "loop_fixture.h"
#include "timed.h"

namespace segway::test {

/// Every parameter identify fits set 10-30 % off the config's, inside what the config's law holds.
inline const std::vector<std::pair<std::string, double>>& identify_truth() {
  static const std::vector<std::pair<std::string, double>> t = {{"plant.link2.mass", 55},
                                                                {"plant.spring.stiffness", 110},
                                                                {"plant.spring.damping", 3.5},
                                                                {"plant.motor.c_u", 2.4},
                                                                {"plant.motor.c_v", 3.0}};
  return t;
}

/// --plant-set KEY=VALUE for each of them (segway-plant's or segway-board-sim's).
inline std::vector<std::string> identify_truth_args() {
  std::vector<std::string> a;
  for (const auto& [key, value] : identify_truth()) a.insert(a.end(), {"--plant-set", key + "=" + std::to_string(value)});
  return a;
}

/// The controller (id 1) exciting the loop: a 3 V chirp for the first 20 s.
inline void start_excited_controller(Loop& loop) {
  loop.controller = std::make_unique<Process>(
      loop.args(SEGWAY_CONTROLLER_BIN, "controller",
                {"--controller-id", "1", "--excite", "chirp", "--excite-amplitude", "3", "--excite-duration", "20"}),
      loop.path("controller.log"));
}

/// segway-analysis identify on the loop's run directory; its JSON (the case fails without it).
inline nlohmann::json run_identify(const Loop& loop, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> a = {SEGWAY_ANALYSIS_BIN, "identify", "--config", SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml",
                                "--run", loop.dir.string(), "--json", loop.path("identify.json")};
  a.insert(a.end(), extra.begin(), extra.end());
  Process p(a, loop.path("identify.log"));
  EXPECT_EQ(p.wait(kTimed ? 120 : 900), 0) << read_file(loop.path("identify.log"));
  return nlohmann::json::parse(read_file(loop.path("identify.json")));
}

/// Each parameter of identify_truth() identified within `tolerance` (relative), printed;
/// returns what was identified, by key.
inline std::map<std::string, double> expect_identified(const nlohmann::json& id, double tolerance) {
  std::map<std::string, double> got;
  for (const auto& [key, value] : identify_truth()) {
    nlohmann::json found;
    for (const auto& q : id["physical"])
      if (q["key"] == key) found = q;
    EXPECT_FALSE(found.is_null()) << key;
    if (found.is_null()) continue;
    const double v = found["value"].get<double>();
    std::printf("%-26s truth %7.4g identified %8.5g ± %.2g (%.2f %%)\n", key.c_str(), value, v, found["se"].get<double>(),
                100 * std::abs(v - value) / value);
    EXPECT_LT(std::abs(v - value), tolerance * value) << key;
    EXPECT_TRUE(found["identified"].get<bool>()) << key;
    got[key] = v;
  }
  return got;
}

}  // namespace segway::test
