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

int p_exit(const json& plant) { return plant["exit_code"].get<int>(); }

/// 6 s (or `duration`) from φ1 = 5° (other states zero) with the plant's own parameters on top of the config.
json run_mismatched(const std::string& name, int domain, const std::vector<std::string>& plant_extra,
                    const std::vector<std::string>& sets = {}, const std::string& duration = "6") {
  std::vector<std::string> all = initial_lean(5);
  all.insert(all.end(), sets.begin(), sets.end());
  Loop loop(name, domain, all);
  loop.start_loop(duration, plant_extra);
  const int rc = loop.plant->wait(60);
  loop.stop_peers();
  json out = {{"plant", loop.summary("plant")}, {"supervisor", loop.summary("supervisor")},
              {"controller", loop.summary("controller")}};
  const auto rows = read_csv(loop.path("telemetry.csv"));
  out["rows"] = rows.size();
  out["controller_log"] = loop.log("controller");
  out["supervisor_events"] = read_file(loop.path("supervisor.jsonl"));
  out["exit"] = rc;
  // The plant's exit code is its outcome's (a fall is 4): every run here ends on its own.
  EXPECT_EQ(rc, p_exit(out["plant"])) << loop.log("plant");
  return out;
}

}  // namespace

TEST(Mismatch, APlantOfOtherParametersRunsTheLoopUnderTheConfigsDigest) {
  int domain = domains::kMismatchFirst;
  for (const auto& [name, set] : {std::pair<const char*, std::string>{"m2_45", "plant.link2.mass=45"},
                                  {"m2_60", "plant.link2.mass=60"}, {"m2_80", "plant.link2.mass=80"},
                                  {"c0_80", "plant.spring.stiffness=80"}, {"c0_130", "plant.spring.stiffness=130"}}) {
    const json r = run_mismatched(std::string("mismatch_") + name, domain++, {"--plant-set", set});
    const json& p = r["plant"];
    std::printf("%s: stabilized %d fell %d safe_stop %d final phi1 %.2f deg phi2 %.2f deg phi0 %.2f rad; applied %d of %d; "
                "model %s; supervisor %s\n",
                name, p["stabilized"].get<bool>(), p["fell"].get<bool>(), p["safe_stop"].get<bool>(),
                p["final_state"]["phi1_deg"].get<double>(), p["final_state"]["phi2_deg"].get<double>(),
                p["final_state"]["phi0"].get<double>(), p["commands_applied"].get<int>(), p["states_published"].get<int>(),
                p["backend"]["model"].dump().c_str(), r["supervisor"]["final_mode"].dump().c_str());
    EXPECT_EQ(p["commands_rejected"]["config_mismatch"].get<int>(), 0) << name << ": one digest for the loop";
    EXPECT_EQ(p["config_digest"], r["controller"]["config_digest"]) << name << ": the plant announces the config's model";
    const std::string key = set.substr(0, set.find('='));
    const double value = std::stod(set.substr(set.find('=') + 1));
    EXPECT_EQ(p["backend"]["model"][key == "plant.link2.mass" ? "m2" : "c0"].get<double>(), value)
        << name << ": the simulated plant integrated its own parameters";
    // Lighter riders and stiffer joints are within what the nominal law tolerates.
    if (std::string(name) == "m2_45" || std::string(name) == "c0_130") expect_upright(p);
  }
}

TEST(RiderOnline, EveryRiderFrom40To120KgIsHeldByTheControllerConfiguredFor50) {
  // controller.rider.online: the controller estimates m2 from the states and the voltages the
  // plant reports applied, and schedules its law; the plant integrates the true rider.
  int domain = domains::kRiderOnlineFirst;
  for (const double m2 : {40.0, 60.0, 80.0, 100.0, 120.0}) {
    char set[64];
    std::snprintf(set, sizeof set, "plant.link2.mass=%g", m2);
    // 9 s: the two-mode law catches from further out than it did and settles slower for it
    // (docs/controllers.md, "maxdoa for two unstable modes": 80 kg from 5°, 0.5° after 7.2 s).
    const json r = run_mismatched("rider_online_" + std::to_string(int(m2)), domain++, {"--plant-set", set},
                                  {"controller.rider.online=true"}, "9");
    const json& p = r["plant"];
    const json& est = r["controller"]["rider"];
    std::printf("rider %g kg, online: outcome %s, final phi1 %.3f deg phi2 %.3f deg, max |phi1| %.2f deg; estimate "
                "%.2f kg (fit %s), converged %d\n",
                m2, p["outcome"].get<std::string>().c_str(), p["final_state"]["phi1_deg"].get<double>(),
                p["final_state"]["phi2_deg"].get<double>(), p["max_abs_phi1_deg"].get<double>(),
                est["estimate_kg"].get<double>(), est["fit_kg"].dump().c_str(), est["converged"].get<bool>());
    EXPECT_TRUE(est["online"].get<bool>());
    EXPECT_TRUE(est["converged"].get<bool>()) << m2;
    EXPECT_EQ(r["exit"], 0) << m2;
    EXPECT_NEAR(est["estimate_kg"].get<double>(), m2, 0.05 * m2) << m2 << ": the estimate within 5 %";
    EXPECT_FALSE(p["safe_stop"].get<bool>()) << m2;
    // The supervisor judged the estimated rider's region (control/rider_envelope.h) once the
    // estimate converged, and let the held rider through.
    const json& env = r["supervisor"]["rider_envelope"];
    std::printf("  supervisor: %s\n", env.dump().c_str());
    EXPECT_GT(env["judged"].get<std::uint64_t>(), 100u) << m2;
    expect_upright(p);
    if (kTimed) {
      EXPECT_LT(std::abs(p["final_state"]["phi1_deg"].get<double>()), 0.5) << m2;
      EXPECT_LT(std::abs(p["final_state"]["phi2_deg"].get<double>()), 0.5) << m2;
    }
  }
}

TEST(RiderOnline, ARiderSteppingOnMidRunIsCaughtWithoutSafeStop) {
  // 50 kg, then 80 kg from plant time 4 s (segway-plant --scenario), the controller
  // configured for 50 with the rider online; and, as the baseline, the same without it.
  const json online = run_mismatched("rider_step_online", domains::kRiderStepOnline, {"--scenario", "rider:t=4,m2=80"},
                                     {"controller.rider.online=true"}, "10");
  const json fixed = run_mismatched("rider_step_fixed", domains::kRiderStepFixed, {"--scenario", "rider:t=4,m2=80"}, {}, "10");
  for (const auto& [name, r] : {std::pair{"online", online}, std::pair{"fixed", fixed}})
    std::printf("rider step 50 -> 80 kg at 4 s, %s: outcome %s, max |phi1| %.2f deg, final phi1 %.3f deg; step at %s\n",
                name, r["plant"]["outcome"].get<std::string>().c_str(), r["plant"]["max_abs_phi1_deg"].get<double>(),
                r["plant"]["final_state"]["phi1_deg"].get<double>(),
                r["plant"]["backend"]["scenario"]["rider_step_at_t"].dump().c_str());
  const json& p = online["plant"];
  EXPECT_NEAR(p["backend"]["scenario"]["rider_step_at_t"].get<double>(), 4.0, 0.01) << "the step happened";
  EXPECT_FALSE(p["safe_stop"].get<bool>());
  expect_upright(p);
  EXPECT_NEAR(online["controller"]["rider"]["estimate_kg"].get<double>(), 80.0, 4.0);
  EXPECT_FALSE(fixed["plant"]["outcome"] == "stabilized") << "without the estimate the nominal law does not hold 80 kg";
}

TEST(RiderOnline, AHeavyRiderTheLawCannotHoldIsStoppedOnThatRidersRegionBeforeTheFall) {
  // 120 kg from φ1 = 12°: beyond that rider's limit angle (10.3°), well inside the configured
  // 50 kg rider's strip. The supervisor judges the estimated rider's region once the estimate has
  // converged and latches SAFE_STOP before a link passes horizontal.
  const json r = run_mismatched("rider_beyond_hold", domains::kRiderBeyondHold, {"--plant-set", "plant.link2.mass=120"},
                                {"controller.rider.online=true", "simulation.initial_state.phi1_deg=12"});
  const json& s = r["supervisor"];
  std::printf("rider 120 kg from 12 deg: outcome %s, supervisor %s (%s), rider envelope %s\n",
              r["plant"]["outcome"].get<std::string>().c_str(), s["final_mode"].get<std::string>().c_str(),
              s["safe_stop_reason"].get<std::string>().c_str(), s["rider_envelope"].dump().c_str());
  EXPECT_EQ(s["final_mode"], "SAFE_STOP") << s.dump(1);
  EXPECT_NE(s["safe_stop_reason"].get<std::string>().find("of the estimated 120 kg rider's region"), std::string::npos)
      << s["safe_stop_reason"];
  EXPECT_GT(s["rider_envelope"]["recovery_checks"].get<std::uint64_t>(), 0u) << s["rider_envelope"];
  EXPECT_TRUE(r["plant"]["safe_stop"].get<bool>()) << r["plant"].dump(1);
  // "safe_stop", not "fell": the latch reached the plant before a link passed horizontal.
  EXPECT_EQ(r["plant"]["outcome"], "safe_stop") << r["plant"].dump(1);
}

TEST(RiderOnline, ARiderBeyondTheScheduledRangeKeepsTheSupervisorDegraded) {
  // The laws scheduled over 45-125 kg, a rider of 40: the estimate converges outside the range,
  // the law answers for its nearest end (which holds this rider), and the supervisor says so:
  // DEGRADED, not SAFE_STOP.
  const json r = run_mismatched("rider_out_of_range", domains::kRiderOutOfRange, {"--plant-set", "plant.link2.mass=40"},
                                {"controller.rider.online=true", "controller.rider.min_kg=45"});
  const json& s = r["supervisor"];
  std::printf("rider 40 kg, range 45-125: outcome %s, estimate %.2f kg, supervisor %s\n",
              r["plant"]["outcome"].get<std::string>().c_str(), r["controller"]["rider"]["estimate_kg"].get<double>(),
              s["mode_seconds"].dump().c_str());
  EXPECT_NEAR(r["controller"]["rider"]["estimate_kg"].get<double>(), 45.0, 0.01) << "the law's rider: the range's end";
  const std::string events = r["supervisor_events"];
  EXPECT_NE(events.find("the rider is outside the range the laws were designed for"), std::string::npos) << events;
  EXPECT_GT(s["mode_seconds"]["DEGRADED"].get<double>(), 3.0) << s["mode_seconds"];
  EXPECT_EQ(s["mode_seconds"]["SAFE_STOP"].get<double>(), 0.0) << s["mode_seconds"];
  expect_upright(r["plant"]);
}

TEST(TwoModes, TheLoopConfiguredForAn80KgRiderHoldsItWithTheTwoModeLawAndTheRegionsSupervisor) {
  // Every service configured for 80 kg: the linearisation has two unstable modes, the controller
  // runs maxdoa's two-mode form and the supervisor judges the region's gauge (not a strip).
  const json r = run_mismatched("two_modes_80", domains::kTwoModes80, {}, {"plant.link2.mass=80"}, "9");
  const json& p = r["plant"];
  const json& s = r["supervisor"];
  std::printf("80 kg, configured: outcome %s, max |phi1| %.2f deg, final phi1 %.3f phi2 %.3f deg; supervisor region "
              "modes %s, max margin %s, final mode %s\n",
              p["outcome"].get<std::string>().c_str(), p["max_abs_phi1_deg"].get<double>(),
              p["final_state"]["phi1_deg"].get<double>(), p["final_state"]["phi2_deg"].get<double>(),
              s["region_modes"].dump().c_str(), s["max_margin"].dump().c_str(), s["final_mode"].dump().c_str());
  EXPECT_EQ(s["region_modes"], 2);
  EXPECT_TRUE(s["strip_available"].get<bool>()) << "the margin is monitored";
  EXPECT_GT(s["max_margin"].get<double>(), 0.0);
  EXPECT_LT(s["max_margin"].get<double>(), 1.0) << "a start of 5 deg is well inside the region";
  EXPECT_FALSE(p["safe_stop"].get<bool>());
  EXPECT_NE(r["controller_log"].get<std::string>().find("two unstable modes"), std::string::npos) << r["controller_log"];
  expect_upright(p);
  if (kTimed) {
    EXPECT_LT(std::abs(p["final_state"]["phi1_deg"].get<double>()), 0.5);
    EXPECT_LT(std::abs(p["final_state"]["phi2_deg"].get<double>()), 0.5);
  }
}
