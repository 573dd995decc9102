// A plant that is not the controller's model, in the real three-process loop: the simulated
// plant integrates its own parameters (segway-plant --plant-set), every service keeps the
// config's model and digest, and a rider who steps on mid-run (--scenario rider:...).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "fault_support.h"
#include "loop_fixture.h"

using namespace segway::test;
using nlohmann::json;

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

/// 6 s from φ1 = 5° (other states zero) with the plant's own parameters on top of the config.
json run_mismatched(const std::string& name, int domain, const std::vector<std::string>& plant_extra) {
  Loop loop(name, domain, {"simulation.initial_state.phi1_deg=5", "simulation.initial_state.phi2_deg=0",
                           "simulation.initial_state.omega0=0"});
  loop.start_supervisor();
  loop.start_controller();
  std::vector<std::string> extra = {"--duration", "6", "--wait-for-supervisor"};
  extra.insert(extra.end(), plant_extra.begin(), plant_extra.end());
  loop.start_plant(extra);
  EXPECT_EQ(loop.plant->wait(60), 0) << loop.log("plant");
  EXPECT_EQ(loop.controller->stop(), 0);
  EXPECT_EQ(loop.supervisor->stop(), 0);
  json out = {{"plant", loop.summary("plant")}, {"supervisor", loop.summary("supervisor")},
              {"controller", loop.summary("controller")}};
  const auto rows = read_csv(loop.path("telemetry.csv"));
  out["rows"] = rows.size();
  return out;
}

}  // namespace

TEST(Mismatch, APlantOfOtherParametersRunsTheLoopUnderTheConfigsDigest) {
  struct Case {
    const char* name;
    std::vector<std::string> sets;
  };
  const std::vector<Case> cases = {{"m2_45", {"plant.link2.mass=45"}},
                                   {"m2_60", {"plant.link2.mass=60"}},
                                   {"m2_80", {"plant.link2.mass=80"}},
                                   {"c0_80", {"plant.spring.stiffness=80"}},
                                   {"c0_130", {"plant.spring.stiffness=130"}}};
  int domain = 101;
  for (const auto& c : cases) {
    std::vector<std::string> extra;
    for (const auto& s : c.sets) extra.insert(extra.end(), {"--plant-set", s});
    const json r = run_mismatched(std::string("mismatch_") + c.name, domain++, extra);
    const json& p = r["plant"];
    std::printf("%s: stabilized %d fell %d safe_stop %d final phi1 %.2f deg phi2 %.2f deg phi0 %.2f rad; applied %d of %d; "
                "model %s; supervisor %s\n",
                c.name, p["stabilized"].get<bool>(), p["fell"].get<bool>(), p["safe_stop"].get<bool>(),
                p["final_state"]["phi1_deg"].get<double>(), p["final_state"]["phi2_deg"].get<double>(),
                p["final_state"]["phi0"].get<double>(), p["commands_applied"].get<int>(), p["states_published"].get<int>(),
                p["backend"]["model"].dump().c_str(), r["supervisor"]["final_mode"].dump().c_str());
    EXPECT_EQ(p["commands_rejected"]["config_mismatch"].get<int>(), 0) << c.name << ": one digest for the loop";
    EXPECT_EQ(p["config_digest"], r["controller"]["config_digest"]) << c.name << ": the plant announces the config's model";
    const std::string key = c.sets[0].substr(0, c.sets[0].find('='));
    const double value = std::stod(c.sets[0].substr(c.sets[0].find('=') + 1));
    EXPECT_EQ(p["backend"]["model"][key == "plant.link2.mass" ? "m2" : "c0"].get<double>(), value)
        << c.name << ": the simulated plant integrated its own parameters";
    // Lighter riders and stiffer joints are within what the nominal law tolerates.
    if (std::string(c.name) == "m2_45" || std::string(c.name) == "c0_130") expect_upright(p);
  }
}
