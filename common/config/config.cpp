#include "config/config.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

namespace segway::config {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

/// Reads one YAML map, remembering which keys were used so that the rest can be refused.
class MapReader {
 public:
  MapReader(const YAML::Node& node, std::string path) : node_(node), path_(std::move(path)) {
    if (node_ && !node_.IsNull() && !node_.IsMap()) throw ConfigError(display(), "must be a map");
  }
  ~MapReader() = default;
  MapReader(const MapReader&) = delete;
  MapReader& operator=(const MapReader&) = delete;

  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  bool has(const std::string& key) const { return node_ && node_.IsMap() && node_[key]; }

  YAML::Node child(const std::string& key) {
    used_.insert(key);
    return has(key) ? node_[key] : YAML::Node();
  }

  double number(const std::string& key, double fallback) {
    if (!has(key)) return absent(key, fallback);
    const YAML::Node n = child(key);
    return to_number(n, key_path(key));
  }
  int integer(const std::string& key, int fallback) {
    const double v = number(key, fallback);
    if (v != std::floor(v) || std::abs(v) > 2e9) throw ConfigError(key_path(key), "must be a whole number");
    return static_cast<int>(v);
  }
  bool boolean(const std::string& key, bool fallback) {
    if (!has(key)) return absent(key, fallback);
    const YAML::Node n = child(key);
    try {
      return n.as<bool>();
    } catch (const YAML::Exception&) {
      throw ConfigError(key_path(key), "must be true or false");
    }
  }
  std::string string(const std::string& key, const std::string& fallback) {
    if (!has(key)) return absent(key, fallback);
    const YAML::Node n = child(key);
    if (!n.IsScalar()) throw ConfigError(key_path(key), "must be a string");
    return n.as<std::string>();
  }

  template <class T>
  T absent(const std::string& key, T fallback) {
    used_.insert(key);
    return fallback;
  }

  /// Refuses every key that no reader asked for.
  void finish() const {
    if (!node_ || !node_.IsMap()) return;
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      if (!used_.count(k)) throw ConfigError(key_path(k), "unknown key");
    }
  }

  static double to_number(const YAML::Node& n, const std::string& where) {
    if (!n.IsScalar()) throw ConfigError(where, "must be a number");
    const std::string s = n.as<std::string>();
    if (s == ".nan" || s == ".NaN" || s == "nan" || s == "NaN") throw ConfigError(where, "must be a finite number (got NaN)");
    double v = 0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      throw ConfigError(where, "must be a number (got '" + s + "')");
    }
    if (!std::isfinite(v)) throw ConfigError(where, "must be a finite number (got " + s + ")");
    return v;
  }

 private:
  std::string display() const { return path_.empty() ? "<root>" : path_; }
  YAML::Node node_;
  std::string path_;
  std::set<std::string> used_;
};

void rule(bool ok, const std::string& key, const std::string& what, double value) {
  if (ok) return;
  std::ostringstream s;
  s << "must be " << what << " (got " << value << ")";
  throw ConfigError(key, s.str());
}

// YAML key of each SegwayParams field, so that model validation errors name the key.
const std::map<std::string, std::string>& field_keys() {
  static const std::map<std::string, std::string> keys = {
      {"M", "plant.wheel.mass"},          {"R", "plant.wheel.radius"},
      {"rho", "plant.wheel.radius_of_gyration"}, {"m1", "plant.link1.mass"},
      {"rho1", "plant.link1.radius_of_gyration"}, {"r1", "plant.link1.com_distance"},
      {"l", "plant.link1.length"},        {"m2", "plant.link2.mass"},
      {"rho2", "plant.link2.radius_of_gyration"}, {"r2", "plant.link2.com_distance"},
      {"g", "plant.gravity"},             {"c0", "plant.spring.stiffness"},
      {"b0", "plant.spring.damping"},     {"u0", "plant.motor.u0"},
      {"c_u", "plant.motor.c_u"},         {"c_v", "plant.motor.c_v"},
      {"stall_torque", "plant.motor.nameplate.stall_torque"},
      {"rated_torque", "plant.motor.nameplate.rated_torque"},
      {"nominal_speed", "plant.motor.nameplate.nominal_speed"},
      {"nominal_voltage", "plant.motor.nameplate.nominal_voltage"}};
  return keys;
}

[[noreturn]] void rethrow_with_key(const std::invalid_argument& e) {
  const std::string msg = e.what();
  const std::string field = msg.substr(0, msg.find(' '));
  const auto it = field_keys().find(field);
  const std::string key = it == field_keys().end() ? field : it->second;
  throw ConfigError(key, msg.substr(msg.find(' ') + 1));
}

SegwayParams read_plant(const YAML::Node& node) {
  SegwayParams p;
  MapReader plant(node, "plant");
  {
    MapReader w(plant.child("wheel"), "plant.wheel");
    p.M = w.number("mass", p.M);
    p.R = w.number("radius", p.R);
    p.rho = w.number("radius_of_gyration", p.rho);
    w.finish();
  }
  {
    MapReader k(plant.child("link1"), "plant.link1");
    p.m1 = k.number("mass", p.m1);
    p.rho1 = k.number("radius_of_gyration", p.rho1);
    p.r1 = k.number("com_distance", p.r1);
    p.l = k.number("length", p.l);
    k.finish();
  }
  {
    MapReader k(plant.child("link2"), "plant.link2");
    p.m2 = k.number("mass", p.m2);
    p.rho2 = k.number("radius_of_gyration", p.rho2);
    p.r2 = k.number("com_distance", p.r2);
    k.finish();
  }
  p.g = plant.number("gravity", p.g);
  {
    MapReader s(plant.child("spring"), "plant.spring");
    p.c0 = s.number("stiffness", p.c0);
    p.b0 = s.number("damping", p.b0);
    s.finish();
  }
  {
    MapReader m(plant.child("motor"), "plant.motor");
    if (m.has("nameplate")) {
      if (m.has("c_u") || m.has("c_v") || m.has("u0"))
        throw ConfigError("plant.motor", "give either nameplate or u0/c_u/c_v, not both");
      MapReader n(m.child("nameplate"), "plant.motor.nameplate");
      MotorNameplate plate;
      plate.stall_torque = n.number("stall_torque", plate.stall_torque);
      plate.rated_torque = n.number("rated_torque", plate.rated_torque);
      plate.nominal_speed = n.number("nominal_speed", plate.nominal_speed);
      plate.nominal_voltage = n.number("nominal_voltage", plate.nominal_voltage);
      n.finish();
      try {
        p.motor = motor_from_nameplate(plate);
      } catch (const std::invalid_argument& e) {
        rethrow_with_key(e);
      }
    } else {
      p.motor.u0 = m.number("u0", p.motor.u0);
      p.motor.c_u = m.number("c_u", p.motor.c_u);
      p.motor.c_v = m.number("c_v", p.motor.c_v);
    }
    m.finish();
  }
  plant.finish();
  try {
    validate(p);
  } catch (const std::invalid_argument& e) {
    rethrow_with_key(e);
  }
  return p;
}

ControllerConfig read_controller(const YAML::Node& node) {
  ControllerConfig c;
  MapReader r(node, "controller");
  c.law = r.string("law", c.law);
  if (c.law != "pole_placement" && c.law != "lqr" && c.law != "maxdoa")
    throw ConfigError("controller.law", "unknown law '" + c.law + "' (known: pole_placement, lqr, maxdoa)");
  c.saturate = r.boolean("saturate", c.saturate);
  {
    MapReader pp(r.child("pole_placement"), "controller.pole_placement");
    c.pole_placement.lambda0 = pp.number("lambda0", c.pole_placement.lambda0);
    rule(c.pole_placement.lambda0 > 0, "controller.pole_placement.lambda0", "> 0", c.pole_placement.lambda0);
    const YAML::Node poles = pp.child("poles");
    if (poles && !poles.IsNull()) {
      for (std::size_t i = 0; i < poles.size(); ++i) {
        const YAML::Node p = poles[i];
        const std::string where = "controller.pole_placement.poles";
        if (p.IsSequence()) c.pole_placement.poles.emplace_back(MapReader::to_number(p[0], where), MapReader::to_number(p[1], where));
        else c.pole_placement.poles.emplace_back(MapReader::to_number(p, where), 0.0);
      }
    }
    pp.finish();
  }
  {
    MapReader q(r.child("lqr"), "controller.lqr");
    const YAML::Node qs = q.child("q");
    if (qs && !qs.IsNull()) for (std::size_t i = 0; i < 6; ++i) c.lqr.q[i] = MapReader::to_number(qs[i], "controller.lqr.q");
    c.lqr.r = q.number("r", c.lqr.r);
    q.finish();
  }
  {
    MapReader m(r.child("maxdoa"), "controller.maxdoa");
    c.maxdoa.unstable_rate = m.number("unstable_rate", c.maxdoa.unstable_rate);
    c.maxdoa.wheel_rate = m.number("wheel_rate", c.maxdoa.wheel_rate);
    c.maxdoa.wheel_authority = m.number("wheel_authority", c.maxdoa.wheel_authority);
    m.finish();
  }
  r.finish();
  return c;
}

SimulatorOptions read_simulation(const YAML::Node& node, Vector6& x0) {
  SimulatorOptions o;
  MapReader r(node, "simulation");
  o.rtol = r.number("rtol", o.rtol);
  rule(o.rtol > 0 && o.rtol < 1, "simulation.rtol", "in (0, 1)", o.rtol);
  o.atol = r.number("atol", o.atol);
  rule(o.atol > 0, "simulation.atol", "> 0", o.atol);
  {
    MapReader s(r.child("initial_state"), "simulation.initial_state");
    x0[kPhi0] = s.number("phi0_deg", 0.0) * kDeg;
    x0[kPhi1] = s.number("phi1_deg", 0.0) * kDeg;
    x0[kPhi2] = s.number("phi2_deg", 0.0) * kDeg;
    x0[kOmega0] = s.number("omega0", 0.0);
    x0[kOmega1] = s.number("omega1", 0.0);
    x0[kOmega2] = s.number("omega2", 0.0);
    rule(std::abs(x0[kPhi1]) < 90 * kDeg, "simulation.initial_state.phi1_deg", "within ±90", x0[kPhi1] / kDeg);
    rule(std::abs(x0[kPhi2]) < 90 * kDeg, "simulation.initial_state.phi2_deg", "within ±90", x0[kPhi2] / kDeg);
    s.finish();
  }
  r.finish();
  return o;
}

LoopConfig read_loop(const YAML::Node& node) {
  LoopConfig l;
  MapReader r(node, "loop");
  l.period_us = r.integer("period_us", l.period_us);
  rule(l.period_us >= 100 && l.period_us <= 1000000, "loop.period_us", "in [100, 1000000]", l.period_us);
  l.deadline_us = r.integer("deadline_us", l.period_us + 2000);
  // Fast DDS 2.9 truncates deadlines to whole ms: one of ≤ 1 ms fires continuously and one
  // equal to the period reports false misses.
  rule(l.deadline_us >= l.period_us + 1000 && l.deadline_us > 1000, "loop.deadline_us",
       ">= period_us + 1000 and > 1000 (Fast DDS truncates deadlines to whole ms)", l.deadline_us);
  l.command_timeout_us = r.integer("command_timeout_us", l.command_timeout_us);
  rule(l.command_timeout_us >= l.period_us, "loop.command_timeout_us", ">= period_us", l.command_timeout_us);
  l.max_command_v = r.number("max_command_v", l.max_command_v);
  rule(l.max_command_v > 0, "loop.max_command_v", "> 0", l.max_command_v);
  r.finish();
  return l;
}

SupervisorConfig read_supervisor(const YAML::Node& node) {
  SupervisorConfig s;
  MapReader r(node, "supervisor");
  s.margin_degraded = r.number("margin_degraded", s.margin_degraded);
  s.margin_safe_stop = r.number("margin_safe_stop", s.margin_safe_stop);
  rule(s.margin_degraded > 0 && s.margin_degraded <= s.margin_safe_stop, "supervisor.margin_degraded",
       "in (0, margin_safe_stop]", s.margin_degraded);
  rule(s.margin_safe_stop > 0, "supervisor.margin_safe_stop", "> 0", s.margin_safe_stop);
  s.command_loss_safe_stop_ms = r.integer("command_loss_safe_stop_ms", s.command_loss_safe_stop_ms);
  rule(s.command_loss_safe_stop_ms > 0, "supervisor.command_loss_safe_stop_ms", "> 0", s.command_loss_safe_stop_ms);
  s.status_period_us = r.integer("status_period_us", s.status_period_us);
  rule(s.status_period_us >= 1000, "supervisor.status_period_us", ">= 1000", s.status_period_us);
  r.finish();
  return s;
}

DdsConfig read_dds(const YAML::Node& node) {
  DdsConfig d;
  MapReader r(node, "dds");
  d.domain = r.integer("domain", d.domain);
  rule(d.domain >= 0 && d.domain <= 232, "dds.domain", "in [0, 232]", d.domain);
  d.qos_file = r.string("qos_file", d.qos_file);
  d.profile = r.string("profile", d.profile);
  r.finish();
  return d;
}

/// "a.b.c=value": sets node[a][b][c] = value, parsed as YAML (so 1e3, true, [1, 2] work).
void apply_override(YAML::Node& root, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) throw ConfigError(assignment, "an override is key.path=value");
  const std::string path = assignment.substr(0, eq);
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw ConfigError(path, std::string("value does not parse: ") + e.what());
  }
  std::vector<std::string> parts;
  std::stringstream ss(path);
  for (std::string part; std::getline(ss, part, '.');) parts.push_back(part);
  if (parts.empty()) throw ConfigError(assignment, "an override is key.path=value");
  // yaml-cpp nodes are handles: walk with copies, assign at the leaf.
  std::vector<YAML::Node> chain{root};
  std::string walked;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    walked += (i ? "." : "") + parts[i];
    if (chain.back().IsScalar() || chain.back().IsSequence())
      throw ConfigError(walked, "is not a map, so '" + path + "' cannot be set");
    YAML::Node next = chain.back()[parts[i]];
    chain.push_back(next);
  }
  if (chain.back().IsScalar() || chain.back().IsSequence())
    throw ConfigError(walked.empty() ? path : walked, "is not a map, so '" + path + "' cannot be set");
  chain.back()[parts.back()] = value;
}

SegwayConfig read_all(const YAML::Node& root);

}  // namespace

SegwayConfig parse_config(const std::string& yaml_text, const std::vector<std::string>& overrides) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError("<file>", std::string("not valid YAML: ") + e.what());
  }
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap()) throw ConfigError("<file>", "the top level must be a map of sections");
  try {
    for (const auto& o : overrides) apply_override(root, o);
  } catch (const YAML::Exception& e) {
    throw ConfigError("--set", std::string("cannot apply the override: ") + e.what());
  }
  try {
    return read_all(root);
  } catch (const YAML::Exception& e) {  // e.g. a key that is not a scalar
    throw ConfigError("<file>", std::string("unexpected YAML structure: ") + e.what());
  }
}

namespace {
SegwayConfig read_all(const YAML::Node& root) {
  SegwayConfig c;
  MapReader r(root, "");
  c.plant = read_plant(r.child("plant"));
  c.controller = read_controller(r.child("controller"));
  c.simulation = read_simulation(r.child("simulation"), c.initial_state);
  c.loop = read_loop(r.child("loop"));
  c.supervisor = read_supervisor(r.child("supervisor"));
  c.dds = read_dds(r.child("dds"));
  r.finish();
  return c;
}
}  // namespace

SegwayConfig load_config(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path);
  if (!in) throw ConfigError("<file>", "cannot read config file '" + path + "'");
  std::stringstream buffer;
  buffer << in.rdbuf();
  SegwayConfig c = parse_config(buffer.str(), overrides);
  // A relative QoS file is relative to the config file's folder, so any working directory works.
  const std::filesystem::path qos(c.dds.qos_file);
  if (qos.is_relative()) c.dds.qos_file = (std::filesystem::path(path).parent_path() / qos).lexically_normal().string();
  return c;
}

}  // namespace segway::config
