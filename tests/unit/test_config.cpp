// YAML config: defaults, overrides, and every kind of refusal names its key.
#include <gtest/gtest.h>

#include <array>
#include <fstream>
#include <map>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "config/config.h"
#include "refusal.h"

using namespace segway;
using segway::config::ConfigError;
using segway::config::parse_config;

namespace {
std::string refusal(const std::string& yaml, const std::vector<std::string>& overrides = {}) {
  return test::refusal<ConfigError>([&] { parse_config(yaml, overrides); });
}

/// The override `set` is refused by a ConfigError naming exactly `key`, which its message starts with.
void expect_refused_naming(const std::string& set, const std::string& key) {
  try {
    parse_config("", {set});
    ADD_FAILURE() << "accepted: " << set;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_EQ(std::string(e.what()).rfind(key + ": ", 0), 0u) << e.what();
  }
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
  EXPECT_EQ(c.controller.law, "maxdoa");
  EXPECT_TRUE(c.controller.saturate);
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

/// A YAML text or an override, and the key its refusal must name.
struct Bad {
  const char* text;
  const char* key;
};
void PrintTo(const Bad& b, std::ostream* os) { *os << b.text; }
std::string param_name(const ::testing::TestParamInfo<Bad>& info) {
  std::string name = std::to_string(info.index) + "_" + info.param.key;
  for (char& ch : name)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return name;
}

class ConfigRefuses : public ::testing::TestWithParam<Bad> {};

TEST_P(ConfigRefuses, NamingTheKey) {
  const std::string msg = refusal(GetParam().text);
  ASSERT_FALSE(msg.empty()) << "accepted: " << GetParam().text;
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
                      Bad{"controller: {pole_placement: {lambda0: 0}}", "controller.pole_placement.lambda0"},
                      Bad{"controller: {lambda0: 3}", "controller.lambda0: unknown key"},  // moved
                      Bad{"controller: {law: foo}", "controller.law"},
                      Bad{"controller: {pole_placement: {poles: [-1, -2]}}", "controller.pole_placement.poles"},
                      Bad{"controller: {pole_placement: {poles: [-1, -2, -3, -4, -5, 6]}}",
                          "controller.pole_placement.poles[5]"},
                      Bad{"controller: {saturate: maybe}", "controller.saturate"},
                      Bad{"loop: {period_us: 0}", "loop.period_us"},
                      Bad{"loop: {period_us: 1000, deadline_us: 1000}", "loop.deadline_us"},
                      Bad{"loop: {period_us: 1500.5}", "loop.period_us"},
                      Bad{"simulation: {initial_state: {phi1_deg: 95}}", "simulation.initial_state.phi1_deg"},
                      Bad{"simulation: {initial_state: {phi3_deg: 1}}", "simulation.initial_state.phi3_deg"},
                      Bad{"supervisor: {margin_degraded: 2}", "supervisor.margin_degraded"},
                      Bad{"dds: {domain: 300}", "dds.domain"}),
    param_name);

TEST(Config, ControllerSpecIsRead) {
  const auto c = parse_config(
      "controller: {law: lqr, saturate: false, lqr: {q: [1, 2, 3, 4, 5, 6], r: 0.5},"
      " maxdoa: {unstable_rate: 4, wheel_rate: 0.3, wheel_authority: 0.5}}");
  EXPECT_EQ(c.controller.law, "lqr");
  EXPECT_FALSE(c.controller.saturate);
  EXPECT_EQ(c.controller.lqr.q, (std::array<double, 6>{1, 2, 3, 4, 5, 6}));
  EXPECT_DOUBLE_EQ(c.controller.lqr.r, 0.5);
  EXPECT_DOUBLE_EQ(c.controller.maxdoa.unstable_rate, 4.0);
  EXPECT_DOUBLE_EQ(c.controller.maxdoa.wheel_rate, 0.3);
  EXPECT_DOUBLE_EQ(c.controller.maxdoa.wheel_authority, 0.5);
  // Absent keys keep the struct's defaults.
  const ControllerSpec spec;
  const auto d = parse_config("controller: {law: pole_placement}");
  EXPECT_EQ(d.controller.lqr.q, spec.lqr.q);
  EXPECT_DOUBLE_EQ(d.controller.maxdoa.wheel_authority, spec.maxdoa.wheel_authority);
}

TEST(Config, ShippedFileHasTheStructDefaultsForTheController) {
  const auto c = config::load_config(SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml");
  const ControllerSpec spec;
  EXPECT_EQ(c.controller.law, "maxdoa");
  EXPECT_EQ(c.controller.saturate, spec.saturate);
  EXPECT_EQ(c.controller.pole_placement.lambda0, spec.pole_placement.lambda0);
  EXPECT_TRUE(c.controller.pole_placement.poles.empty());
  EXPECT_EQ(c.controller.lqr.q, spec.lqr.q);
  EXPECT_EQ(c.controller.lqr.r, spec.lqr.r);
  EXPECT_EQ(c.controller.maxdoa.unstable_rate, spec.maxdoa.unstable_rate);
  EXPECT_EQ(c.controller.maxdoa.wheel_rate, spec.maxdoa.wheel_rate);
  EXPECT_EQ(c.controller.maxdoa.wheel_authority, spec.maxdoa.wheel_authority);
}

TEST(Config, UnknownLawNamesTheKnownOnes) {
  EXPECT_EQ(refusal("", {"controller.law=foo"}),
            "controller.law: unknown law 'foo' (known: pole_placement, lqr, maxdoa)");
}

TEST(Config, RefusalNamesTheKeyAndTheRule) {
  EXPECT_EQ(refusal("", {"plant.spring.damping=-1"}), "plant.spring.damping: must be >= 0 (got -1)");
  EXPECT_EQ(refusal("", {"controller.maxdoa.wheel_authority=1.5"}),
            "controller.maxdoa.wheel_authority: must be in (0, 1) (got 1.5)");
  EXPECT_EQ(refusal("", {"loop.command_timeout_us=500"}), "loop.command_timeout_us: must be >= period_us (got 500)");
}

class ConfigRefusesOverride : public ::testing::TestWithParam<Bad> {};

TEST_P(ConfigRefusesOverride, NamingExactlyTheKey) { expect_refused_naming(GetParam().text, GetParam().key); }

INSTANTIATE_TEST_SUITE_P(
    NewControllerKeys, ConfigRefusesOverride,
    ::testing::Values(Bad{"controller.law=foo", "controller.law"},
                      Bad{"controller.saturate=3", "controller.saturate"},
                      Bad{"controller.pole_placement.lambda0=-3", "controller.pole_placement.lambda0"},
                      Bad{"controller.pole_placement.poles=[-1,-2,-3,-4,-5,[1,1]]", "controller.pole_placement.poles[5]"},
                      Bad{"controller.pole_placement.poles=[-1,-2,-3]", "controller.pole_placement.poles"},
                      Bad{"controller.lqr.q=[1,2,3]", "controller.lqr.q"},
                      Bad{"controller.lqr.q=7", "controller.lqr.q"},
                      Bad{"controller.lqr.q=[1,2,3,4,5,-6]", "controller.lqr.q[5]"},
                      Bad{"controller.lqr.q=[1,2,x,4,5,6]", "controller.lqr.q[2]"},
                      Bad{"controller.lqr.r=0", "controller.lqr.r"},
                      Bad{"controller.maxdoa.unstable_rate=0", "controller.maxdoa.unstable_rate"},
                      Bad{"controller.maxdoa.wheel_rate=-0.6", "controller.maxdoa.wheel_rate"},
                      Bad{"controller.maxdoa.wheel_authority=1.5", "controller.maxdoa.wheel_authority"},
                      Bad{"controller.maxdoa.wheel_authority=0", "controller.maxdoa.wheel_authority"},
                      Bad{"controller.maxdoa.wheel_authority=1", "controller.maxdoa.wheel_authority"},
                      Bad{"controller.maxdoa.catch_rate=0", "controller.maxdoa.catch_rate"},
                      Bad{"controller.lqr.s=1", "controller.lqr.s"},
                      // Cross-key rules name the key they constrain.
                      Bad{"plant.motor.nameplate.rated_torque=50", "plant.motor.nameplate.rated_torque"},
                      Bad{"plant.motor.nameplate.stall_torque=0", "plant.motor.nameplate.stall_torque"},
                      Bad{"plant.motor.nameplate.rated_torque=-1", "plant.motor.nameplate.rated_torque"},
                      Bad{"plant.motor.nameplate.nominal_voltage=0", "plant.motor.nameplate.nominal_voltage"},
                      Bad{"loop.command_timeout_us=999", "loop.command_timeout_us"},
                      Bad{"loop.period_us=5000", "loop.command_timeout_us"},
                      Bad{"supervisor.margin_safe_stop=0.5", "supervisor.margin_degraded"},
                      Bad{"simulation.initial_state.phi2_deg=-90", "simulation.initial_state.phi2_deg"}),
    param_name);

TEST(Config, DeadlineDefaultFollowsThePeriod) {
  const auto c = parse_config("", {"loop.period_us=5000", "loop.command_timeout_us=5000"});
  EXPECT_EQ(c.loop.deadline_us, 7000);
  EXPECT_EQ(parse_config("").loop.deadline_us, 3000);
}

TEST(Config, EveryDeclaredKeyIsInTheShippedFileOrHasADefault) {
  const YAML::Node shipped = YAML::LoadFile(SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml");
  for (const auto& k : config::declared_keys()) {
    YAML::Node n = YAML::Clone(shipped);
    std::stringstream parts(k.path);
    bool present = true;
    for (std::string part; present && std::getline(parts, part, '.');) {
      present = n.IsMap() && n[part];
      if (present) n = n[part];
    }
    EXPECT_TRUE(present || !k.default_value.empty()) << k.path;
    // Only the nameplate, an alternative to u0/c_u/c_v, is left out of the shipped file.
    if (!present) EXPECT_EQ(k.path.rfind("plant.motor.nameplate.", 0), 0u) << k.path << " is not in segway.yaml";
    EXPECT_FALSE(k.type.empty()) << k.path;
    EXPECT_FALSE(k.doc.empty()) << k.path;
  }
}

TEST(Config, DeclaredKeyRefusalNamesExactlyTheDeclaredPath) {
  for (const auto& k : config::declared_keys()) expect_refused_naming(k.path + "={not: a value}", k.path);
}

TEST(Config, EveryDefaultObeysItsRule) {
  for (const auto& k : config::declared_keys()) {
    if (k.path == "loop.deadline_us") continue;  // "period_us + 2000": derived, not a value
    EXPECT_NO_THROW(parse_config("", {k.path + "=" + k.default_value})) << k.path << "=" << k.default_value;
  }
  std::map<std::string, std::string> defaults;
  for (const auto& k : config::declared_keys()) defaults[k.path] = k.default_value;
  EXPECT_EQ(defaults.at("controller.law"), "maxdoa");
  EXPECT_EQ(defaults.at("controller.lqr.q"), "[1, 100, 100, 1, 1, 1]");
  EXPECT_EQ(defaults.at("controller.maxdoa.wheel_authority"), "0.4");
  EXPECT_EQ(defaults.at("simulation.rtol"), "1e-10");
  EXPECT_EQ(defaults.at("loop.deadline_us"), "period_us + 2000");
}

TEST(Config, HostAddressesAreIpv4AndAnAddressNeedsPeers) {
  const auto c = parse_config("", {"dds.address=10.77.0.1", "dds.peers=[10.77.0.1, 10.77.0.2, 10.77.0.3]"});
  EXPECT_EQ(c.dds.address, "10.77.0.1");
  EXPECT_EQ(c.dds.peers, (std::vector<std::string>{"10.77.0.1", "10.77.0.2", "10.77.0.3"}));
  EXPECT_TRUE(parse_config("").dds.address.empty());
  EXPECT_TRUE(parse_config("").dds.peers.empty());
  EXPECT_EQ(refusal("", {"dds.address=10.77.0.300"}).rfind("dds.address: must be an IPv4 address", 0), 0u);
  EXPECT_EQ(refusal("", {"dds.address=plant.local", "dds.peers=[10.0.0.1]"}).rfind("dds.address:", 0), 0u);
  EXPECT_EQ(refusal("", {"dds.peers=[10.0.0.1, nope]"}).rfind("dds.peers[1]: must be an IPv4 address", 0), 0u);
  EXPECT_EQ(refusal("", {"dds.peers=[10.0.0.1, 10.0.0.1]"}).rfind("dds.peers[1]: repeats", 0), 0u);
  EXPECT_EQ(refusal("", {"dds.address=10.0.0.1"}).rfind("dds.peers: not empty when dds.address is set", 0), 0u);
  // Peers alone are fine: the profile's own address, other peers (e.g. a second loopback).
  EXPECT_NO_THROW(parse_config("", {"dds.peers=[127.0.0.1]"}));
}

TEST(Config, DiscoveryServersAreAddressesWithPorts) {
  EXPECT_EQ(parse_config("", {"dds.discovery_server=127.0.0.1:11811"}).dds.discovery_server, "127.0.0.1:11811");
  EXPECT_NO_THROW(parse_config("", {"dds.discovery_server=\"10.0.0.1:11811;10.0.0.2:11812\""}));
  EXPECT_NO_THROW(parse_config("", {"dds.discovery_server=\";10.0.0.2\""})) << "server id 0 unused, id 1 on 7400-based port";
  EXPECT_TRUE(parse_config("").dds.discovery_server.empty());
  EXPECT_EQ(refusal("", {"dds.discovery_server=10.0.0.1:0"}).rfind("dds.discovery_server: entry '10.0.0.1:0'", 0), 0u);
  EXPECT_EQ(refusal("", {"dds.discovery_server=server:11811"}).rfind("dds.discovery_server: entry", 0), 0u);
  EXPECT_EQ(refusal("", {"dds.discovery_server=\"10.0.0.1:70000\""}).rfind("dds.discovery_server: entry", 0), 0u);
  EXPECT_EQ(refusal("", {"dds.discovery_server=\";\""}).rfind("dds.discovery_server: names no server", 0), 0u);
}

TEST(Config, ModelDigestCoversTheModelAndTheLoopOnly) {
  const auto base = parse_config("");
  const std::uint64_t d = config::model_digest(base);
  EXPECT_NE(d, 0u);
  EXPECT_EQ(config::digest_hex(d).size(), 16u);
  EXPECT_EQ(config::model_digest(parse_config("")), d) << "deterministic";
  const std::string text = config::model_digest_text(base);
  EXPECT_NE(text.find("plant.spring.stiffness=100\n"), std::string::npos) << text;
  EXPECT_NE(text.find("loop.controllers=[1]\n"), std::string::npos) << text;
  EXPECT_EQ(text.find("plant.serial."), std::string::npos);
  EXPECT_EQ(text.find("dds."), std::string::npos);
  for (const std::string change : {"plant.spring.stiffness=101", "plant.spring.stiffness=100.00000000000001",
                                   "plant.motor.u0=23", "loop.period_us=2000", "loop.controllers=[1, 2]",
                                   "loop.command_timeout_us=4000"})
    EXPECT_NE(config::model_digest(parse_config("", {change})), d) << change;
  for (const std::string same : {"simulation.initial_state.phi1_deg=3", "supervisor.margin_degraded=0.7",
                                 "dds.domain=7", "controller.law=lqr", "plant.serial.baud=115200",
                                 "simulation.rtol=1e-8"})
    EXPECT_EQ(config::model_digest(parse_config("", {same})), d) << same << " is not the shared model";
  // A motor given by its nameplate is the same model as the u0/c_u/c_v it becomes.
  const auto plate = parse_config("", {"plant.motor.nameplate={stall_torque: 6, rated_torque: 3, nominal_speed: 10, "
                                       "nominal_voltage: 24}"});
  config::SegwayConfig same_motor = base;
  same_motor.plant.motor = plate.plant.motor;
  EXPECT_EQ(config::model_digest(plate), config::model_digest(same_motor));
}
