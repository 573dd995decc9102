// YAML config: defaults, overrides, and every kind of refusal names its key.
#include <gtest/gtest.h>

#include <fstream>

#include "config/config.h"

using namespace segway;
using segway::config::ConfigError;
using segway::config::parse_config;

namespace {
std::string refusal(const std::string& yaml, const std::vector<std::string>& overrides = {}) {
  try {
    parse_config(yaml, overrides);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Config, ShippedFileLoadsWithThePapersValues) {
  const auto c = config::load_config(SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml");
  EXPECT_DOUBLE_EQ(c.plant.m2, 50.0);
  EXPECT_DOUBLE_EQ(c.plant.rho2, 0.3);
  EXPECT_DOUBLE_EQ(c.plant.c0, 100.0);
  EXPECT_DOUBLE_EQ(c.plant.motor.c_v, 4.0);
  EXPECT_NEAR(c.initial_state[kPhi1], 12.7 * M_PI / 180, 1e-15);
  EXPECT_EQ(c.loop.period_us, 1000);
}

TEST(Config, EmptyFileGivesDefaults) {
  const auto c = parse_config("");
  EXPECT_DOUBLE_EQ(c.plant.M, 10.0);
  EXPECT_EQ(c.controller.pole_placement.lambda0, 3.0);
}

TEST(Config, OverridesApplyBeforeValidation) {
  const auto c = parse_config("", {"plant.spring.stiffness=250", "controller.pole_placement.poles=[-1,-2,-3,-4,[-1,1],[-1,-1]]"});
  EXPECT_DOUBLE_EQ(c.plant.c0, 250.0);
  ASSERT_EQ(c.controller.pole_placement.poles.size(), 6u);
  EXPECT_EQ(c.controller.pole_placement.poles[4], std::complex<double>(-1, 1));
  EXPECT_NE(refusal("", {"plant.spring.stifness=250"}).find("plant.spring.stifness: unknown key"), std::string::npos);
}

TEST(Config, NameplateMotor) {
  const auto c = parse_config(
      "plant: {motor: {nameplate: {stall_torque: 60, rated_torque: 30, nominal_speed: 10, nominal_voltage: 30}}}");
  EXPECT_DOUBLE_EQ(c.plant.motor.c_u, 2.0);
  EXPECT_DOUBLE_EQ(c.plant.motor.c_v, 3.0);
  EXPECT_DOUBLE_EQ(c.plant.motor.u0, 30.0);
  EXPECT_NE(refusal("plant: {motor: {u0: 3, nameplate: {stall_torque: 1}}}").find("plant.motor"), std::string::npos);
  EXPECT_NE(refusal("plant: {motor: {nameplate: {nominal_speed: 0}}}").find("plant.motor.nameplate.nominal_speed"),
            std::string::npos);
}

struct Bad {
  const char* yaml;
  const char* key;
};

class ConfigRefuses : public ::testing::TestWithParam<Bad> {};

TEST_P(ConfigRefuses, NamingTheKey) {
  const std::string msg = refusal(GetParam().yaml);
  ASSERT_FALSE(msg.empty()) << "accepted: " << GetParam().yaml;
  EXPECT_NE(msg.find(GetParam().key), std::string::npos) << msg;
}

INSTANTIATE_TEST_SUITE_P(
    AllKinds, ConfigRefuses,
    ::testing::Values(Bad{"plant: {wheel: {mass: -10}}", "plant.wheel.mass"},
                      Bad{"plant: {wheel: {mass: 0}}", "plant.wheel.mass"},
                      Bad{"plant: {wheel: {radius: 0}}", "plant.wheel.radius"},
                      Bad{"plant: {link1: {length: -0.5}}", "plant.link1.length"},
                      Bad{"plant: {link2: {com_distance: 0}}", "plant.link2.com_distance"},
                      Bad{"plant: {link2: {radius_of_gyration: -1}}", "plant.link2.radius_of_gyration"},
                      Bad{"plant: {spring: {stiffness: -1}}", "plant.spring.stiffness"},
                      Bad{"plant: {spring: {damping: -5}}", "plant.spring.damping"},
                      Bad{"plant: {motor: {c_v: -4}}", "plant.motor.c_v"},
                      Bad{"plant: {motor: {u0: 0}}", "plant.motor.u0"},
                      Bad{"plant: {motor: {u0: -24}}", "plant.motor.u0"},
                      Bad{"plant: {spring: {stiffness: .nan}}", "plant.spring.stiffness"},
                      Bad{"plant: {spring: {stiffness: .inf}}", "plant.spring.stiffness"},
                      Bad{"plant: {wheel: {mass: heavy}}", "plant.wheel.mass"},
                      Bad{"plant: {gravity: 0}", "plant.gravity"},
                      Bad{"plant: {wheels: {mass: 10}}", "plant.wheels: unknown key"},
                      Bad{"plantt: {}", "plantt: unknown key"},
                      Bad{"controller: {lambda0: 0}", "controller.lambda0"},
                      Bad{"controller: {law: lqr}", "controller.law"},
                      Bad{"controller: {poles: [-1, -2]}", "controller.poles"},
                      Bad{"controller: {poles: [-1, -2, -3, -4, -5, 6]}", "controller.poles[5]"},
                      Bad{"controller: {saturate: maybe}", "controller.saturate"},
                      Bad{"loop: {period_us: 0}", "loop.period_us"},
                      Bad{"loop: {period_us: 1000, deadline_us: 1000}", "loop.deadline_us"},
                      Bad{"loop: {period_us: 1500.5}", "loop.period_us"},
                      Bad{"simulation: {initial_state: {phi1_deg: 95}}", "simulation.initial_state.phi1_deg"},
                      Bad{"simulation: {initial_state: {phi3_deg: 1}}", "simulation.initial_state.phi3_deg"},
                      Bad{"supervisor: {margin_degraded: 2}", "supervisor.margin_degraded"},
                      Bad{"dds: {domain: 300}", "dds.domain"}),
    [](const ::testing::TestParamInfo<Bad>& info) {
      std::string name = std::to_string(info.index) + "_" + info.param.key;
      for (char& ch : name)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      return name;
    });
