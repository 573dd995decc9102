// Identification end to end (issue 16's bring-up): the three real processes, the simulated
// plant's parameters away from the config's, the controller exciting it (--excite chirp),
// then segway-analysis identify on the run's telemetry, its --write-config, and a run with
// the identified config.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "loop_fixture.h"
#include "timed.h"

using namespace segway::test;
using nlohmann::json;

TEST(Identify, AnExcitedRunOfTheLoopGivesThePlantWithinThreePercentAndItsConfig) {
  // The truth: every fitted parameter 10-30 % off the config's, inside what the config's law holds.
  const std::vector<std::pair<std::string, double>> truth = {{"plant.link2.mass", 55},
                                                             {"plant.spring.stiffness", 110},
                                                             {"plant.spring.damping", 3.5},
                                                             {"plant.motor.c_u", 2.4},
                                                             {"plant.motor.c_v", 3.0}};
  Loop loop("identify_loop", domains::kIdentifyLoop,
            {"simulation.initial_state.phi1_deg=3", "simulation.initial_state.phi2_deg=0",
             "simulation.initial_state.omega0=0"});
  loop.start_supervisor();
  loop.controller = std::make_unique<Process>(
      loop.args(SEGWAY_CONTROLLER_BIN, "controller",
                {"--controller-id", "1", "--excite", "chirp", "--excite-amplitude", "3", "--excite-duration", "20"}),
      loop.path("controller.log"));
  // In real time in the release build; under a sanitizer the loop overruns too often for a
  // run without gaps, so lockstep there (the same data, without the round trip's delay).
  std::vector<std::string> plant = {"--duration", "24", "--wait-for-supervisor"};
  if (!kTimed) plant.push_back("--lockstep");
  for (const auto& [key, value] : truth) plant.insert(plant.end(), {"--plant-set", key + "=" + std::to_string(value)});
  loop.start_plant(plant);
  const int rc = loop.plant->wait(kTimed ? 90 : 600);
  EXPECT_EQ(loop.controller->stop(), 0);
  EXPECT_EQ(loop.supervisor->stop(), 0);
  const json p = loop.summary("plant"), c = loop.summary("controller"), s = loop.summary("supervisor");
  // The excitation ran, inside the region's margin, and the loop ended upright once it stopped.
  EXPECT_EQ(rc, 0) << p.dump(1);
  EXPECT_EQ(p["outcome"], "stabilized") << p.dump(1);
  EXPECT_GT(c["excitation"]["excited_states"].get<std::uint64_t>(), 19000u) << c["excitation"];
  EXPECT_LT(c["excitation"]["max_margin"].get<double>(), 0.5) << c["excitation"];
  EXPECT_EQ(s["mode_seconds"]["SAFE_STOP"].get<double>(), 0.0) << s.dump(1);

  const std::string written = loop.path("identified.yaml");
  Process a({SEGWAY_ANALYSIS_BIN, "identify", "--config", SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml", "--run",
             loop.dir.string(), "--json", loop.path("identify.json"), "--write-config", written},
            loop.path("identify.log"));
  ASSERT_EQ(a.wait(kTimed ? 120 : 900), 0) << read_file(loop.path("identify.log"));
  const json id = json::parse(read_file(loop.path("identify.json")));
  const YAML::Node cfg = YAML::LoadFile(written);
  for (const auto& [key, value] : truth) {
    json found;
    for (const auto& q : id["physical"])
      if (q["key"] == key) found = q;
    ASSERT_FALSE(found.is_null()) << key;
    const double got = found["value"].get<double>();
    std::printf("%-26s truth %7.4g identified %8.5g ± %.2g (%.2f %%)\n", key.c_str(), value, got,
                found["se"].get<double>(), 100 * std::abs(got - value) / value);
    EXPECT_LT(std::abs(got - value), 0.03 * value) << key;
    EXPECT_TRUE(found["identified"].get<bool>()) << key;
    // --write-config put it where the key says.
    YAML::Node n = cfg;  // reset(), not =: assigning a Node writes through it
    std::size_t from = 0;
    for (std::size_t dot; (dot = key.find('.', from)) != std::string::npos; from = dot + 1)
      n.reset(n[key.substr(from, dot - from)]);
    ASSERT_TRUE(n[key.substr(from)]) << key << " not in " << written;
    EXPECT_DOUBLE_EQ(n[key.substr(from)].as<double>(), got) << key;
  }

  // The loop on the identified config: the config's law now designed for the machine it drives.
  Loop again("identify_loop_again", domains::kIdentifyLoop, {"simulation.initial_state.phi1_deg=5"});
  again.common[1] = written;
  again.start_supervisor();
  again.start_controller();
  std::vector<std::string> plant2 = {"--duration", "10", "--wait-for-supervisor"};
  for (const auto& [key, value] : truth) plant2.insert(plant2.end(), {"--plant-set", key + "=" + std::to_string(value)});
  again.start_plant(plant2);
  EXPECT_EQ(again.plant->wait(kTimed ? 60 : 300), 0) << again.log("plant");
  EXPECT_EQ(again.controller->stop(), 0);
  EXPECT_EQ(again.supervisor->stop(), 0);
  EXPECT_EQ(again.summary("plant")["outcome"], "stabilized") << again.summary("plant").dump(1);
}
