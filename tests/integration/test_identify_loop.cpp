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

#include "identify_support.h"

using namespace segway::test;
using nlohmann::json;

TEST(Identify, AnExcitedRunOfTheLoopGivesThePlantWithinThreePercentAndItsConfig) {
  Loop loop("identify_loop", domains::kIdentifyLoop, initial_lean(3));
  loop.start_supervisor();
  start_excited_controller(loop);
  // In real time in the release build; under a sanitizer the loop overruns too often for a
  // run without gaps, so lockstep there (the same data, without the round trip's delay).
  std::vector<std::string> plant = {"--duration", "24", "--wait-for-supervisor"};
  if (!kTimed) plant.push_back("--lockstep");
  for (const auto& a : identify_truth_args()) plant.push_back(a);
  loop.start_plant(plant);
  const int rc = loop.plant->wait(kTimed ? 90 : 600);
  loop.stop_peers();
  const json p = loop.summary("plant"), c = loop.summary("controller"), s = loop.summary("supervisor");
  // The excitation ran, inside the region's margin, and the loop ended upright once it stopped.
  EXPECT_EQ(rc, 0) << p.dump(1);
  EXPECT_EQ(p["outcome"], "stabilized") << p.dump(1);
  // The states the controller received in the first 20 s (a loaded machine loses some).
  EXPECT_GT(c["excitation"]["excited_states"].get<std::uint64_t>(), 15000u) << c["excitation"];
  EXPECT_LT(c["excitation"]["max_margin"].get<double>(), 0.5) << c["excitation"];
  EXPECT_EQ(s["mode_seconds"]["SAFE_STOP"].get<double>(), 0.0) << s.dump(1);

  const std::string written = loop.path("identified.yaml");
  // Under a sanitizer the linear stage alone (on lockstep's exact states it is exact too): the
  // output-error stage is Identify.*'s under the sanitizers, and takes 45 s of ASan here.
  std::vector<std::string> identify_args = {"--write-config", written};
  if (!kTimed) identify_args.push_back("--no-refine");
  const json id = run_identify(loop, identify_args);
  const auto got = expect_identified(id, 0.03);
  // --write-config put each where its key says.
  const YAML::Node cfg = YAML::LoadFile(written);
  for (const auto& [key, value] : got) {
    YAML::Node n = cfg;  // reset(), not =: assigning a Node writes through it
    std::size_t from = 0;
    for (std::size_t dot; (dot = key.find('.', from)) != std::string::npos; from = dot + 1)
      n.reset(n[key.substr(from, dot - from)]);
    ASSERT_TRUE(n[key.substr(from)]) << key << " not in " << written;
    EXPECT_DOUBLE_EQ(n[key.substr(from)].as<double>(), value) << key;
  }

  // The loop on the identified config: the config's law now designed for the machine it drives.
  Loop again("identify_loop_again", domains::kIdentifyLoop, {"simulation.initial_state.phi1_deg=5"});
  again.common[1] = written;
  again.start_loop("10", identify_truth_args());
  ASSERT_NO_FATAL_FAILURE(again.finish(kTimed ? 60 : 300));
  EXPECT_EQ(again.summary("plant")["outcome"], "stabilized") << again.summary("plant").dump(1);
}
