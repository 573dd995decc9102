#include "config/config.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <complex>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <type_traits>
#include <utility>

#include <arpa/inet.h>

#include <yaml-cpp/yaml.h>

namespace segway::config {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// What the reader fills: the configuration, and what the YAML states in its own terms
/// before it becomes a configuration field (the nameplate becomes MotorParams in finish()).
struct Draft {
  SegwayConfig cfg;
  MotorNameplate nameplate;
  std::set<std::string> given;  ///< dotted paths present in the YAML: keys and sections

  bool has(const std::string& path) const { return given.count(path) > 0; }
};

// ---------------------------------------------------------------------------------------
// Values as text, and the scalar readers (every refusal names the key).

/// The shortest text that reads back to v (1e-10, 0.25, 100); whole numbers without an
/// exponent (1000000, not 1e+06).
std::string text_of(double v) {
  std::array<char, 32> buf{};
  const bool whole = v == std::floor(v) && std::abs(v) < 1e15;
  const auto r = whole ? std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::fixed)
                       : std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), r.ptr);
}

double to_number(const YAML::Node& n, const std::string& where) {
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

int to_integer(const YAML::Node& n, const std::string& where) {
  const double v = to_number(n, where);
  if (v != std::floor(v) || std::abs(v) > 2e9) throw ConfigError(where, "must be a whole number");
  return static_cast<int>(v);
}

bool to_bool(const YAML::Node& n, const std::string& where) {
  try {
    if (n.IsScalar()) return n.as<bool>();
  } catch (const YAML::Exception&) {
  }
  throw ConfigError(where, "must be true or false");
}

std::string to_text(const YAML::Node& n, const std::string& where) {
  if (!n.IsScalar()) throw ConfigError(where, "must be a string");
  return n.as<std::string>();
}

// ---------------------------------------------------------------------------------------
// Rules.

/// An interval, open or closed at either end; an infinite end is no bound.
struct Interval {
  double lo = -kInf;
  double hi = kInf;
  bool lo_open = true;
  bool hi_open = true;

  bool contains(double v) const { return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi); }

  /// "> 0", ">= 0", "in (0, 1)", "in [100, 1000000]"; empty when unbounded.
  std::string text() const {
    const bool has_lo = lo > -kInf;
    const bool has_hi = hi < kInf;
    if (!has_lo && !has_hi) return "";
    if (!has_hi) return (lo_open ? "> " : ">= ") + text_of(lo);
    if (!has_lo) return (hi_open ? "< " : "<= ") + text_of(hi);
    return std::string("in ") + (lo_open ? "(" : "[") + text_of(lo) + ", " + text_of(hi) + (hi_open ? ")" : "]");
  }
};

Interval any_value() { return {}; }
Interval greater(double a) { return {a, kInf, true, true}; }
Interval at_least(double a) { return {a, kInf, false, true}; }
Interval open_interval(double a, double b) { return {a, b, true, true}; }
Interval closed_interval(double a, double b) { return {a, b, false, false}; }

[[noreturn]] void refuse(const std::string& key, const std::string& rule, double got) {
  throw ConfigError(key, "must be " + rule + " (got " + text_of(got) + ")");
}

void require(const Interval& rule, double v, const std::string& key) {
  if (!rule.contains(v)) refuse(key, rule.text(), v);
}

// ---------------------------------------------------------------------------------------
// Bindings: where a key's value goes.

/// Reads and writes one field of the draft, as a value of the key's type.
template <class T>
struct Binding {
  std::function<T(const Draft&)> get;
  std::function<void(Draft&, T)> set;
};

/// A field reached from the draft through a chain of member pointers, first &Draft::cfg or
/// &Draft::nameplate: member(&Draft::cfg, &SegwayConfig::plant, &SegwayParams::b0).
template <class Root, class... Ms>
auto member(Root Draft::*root, Ms... ms) {
  using T = std::remove_cvref_t<decltype(((std::declval<Draft&>().*root) .* ... .* ms))>;
  return Binding<T>{[=](const Draft& d) -> T { return ((d.*root) .* ... .* ms); },
                    [=](Draft& d, T v) { ((d.*root) .* ... .* ms) = std::move(v); }};
}

/// A field of the configuration: cfg(&SegwayConfig::loop, &LoopConfig::period_us).
template <class... Ms>
auto cfg(Ms... ms) {
  return member(&Draft::cfg, ms...);
}

/// A field of the motor nameplate (plant.motor.nameplate.*).
template <class M>
auto plate(M m) {
  return member(&Draft::nameplate, m);
}

/// An initial angle: read in degrees, stored in radians in SegwayConfig::initial_state.
Binding<double> degrees(StateIndex i) {
  return {[i](const Draft& d) { return d.cfg.initial_state[i] / kRadPerDeg; },
          [i](Draft& d, double v) { d.cfg.initial_state[i] = v * kRadPerDeg; }};
}

/// An initial rate [rad/s] in SegwayConfig::initial_state.
Binding<double> rate(StateIndex i) {
  return {[i](const Draft& d) { return d.cfg.initial_state[i]; },
          [i](Draft& d, double v) { d.cfg.initial_state[i] = v; }};
}

// ---------------------------------------------------------------------------------------
// Key declarations.

/// One key: what the docs show, and how it is read into the draft.
struct Key {
  KeyInfo info;                                            ///< default_value is filled by declared_keys()
  std::function<void(const YAML::Node&, Draft&)> read;     ///< parse, check the rule, store
  std::function<std::string(const Draft&)> value_text;     ///< the current value as YAML text
  std::function<void(Draft&)> derive = {};                 ///< when absent: a default from other keys
};

/// "a, b, c": each element of r as text(element).
template <class R, class F>
std::string joined(const R& r, F text) {
  std::string s;
  for (const auto& x : r) {
    if (!s.empty()) s += ", ";
    s += text(x);
  }
  return s;
}

/// "[a, b, c]".
template <class R, class F>
std::string list_text(const R& r, F text) {
  return std::string("[").append(joined(r, text)).append("]");
}

/// A number (Binding<double>) or an integer (Binding<int>) obeying the rule.
template <class T>
Key number(std::string path, Binding<T> b, Interval rule, std::string units, std::string doc) {
  constexpr bool whole = std::is_same_v<T, int>;
  return {{path, whole ? "integer" : "number", std::move(units), "", rule.text(), std::move(doc)},
          [path, b, rule](const YAML::Node& n, Draft& d) {
            const T v = static_cast<T>(whole ? to_integer(n, path) : to_number(n, path));
            require(rule, v, path);
            b.set(d, v);
          },
          [b](const Draft& d) {
            if constexpr (whole)
              return std::to_string(b.get(d));
            else
              return text_of(b.get(d));
          }};
}

Key boolean(std::string path, Binding<bool> b, std::string doc) {
  return {{path, "bool", "", "", "", std::move(doc)},
          [path, b](const YAML::Node& n, Draft& d) { b.set(d, to_bool(n, path)); },
          [b](const Draft& d) { return std::string(b.get(d) ? "true" : "false"); }};
}

Key text(std::string path, Binding<std::string> b, std::string doc) {
  return {{path, "string", "", "", "", std::move(doc)},
          // "key:" with no value is the empty string (the default of the optional text keys).
          [path, b](const YAML::Node& n, Draft& d) { b.set(d, n.IsNull() ? std::string() : to_text(n, path)); },
          [b](const Draft& d) { return b.get(d); }};
}

/// A string from a fixed set; any other is refused as "unknown <noun> 'x' (known: a, b)".
Key one_of(std::string path, Binding<std::string> b, std::string noun, std::vector<std::string> options,
           std::string doc) {
  const std::string known = joined(options, [](const std::string& o) { return o; });
  return {{path, "string", "", "", "one of: " + known, std::move(doc)},
          [path, b, noun, options, known](const YAML::Node& n, Draft& d) {
            const std::string v = to_text(n, path);
            if (std::ranges::find(options, v) == options.end())
              throw ConfigError(path, "unknown " + noun + " '" + v + "' (known: " + known + ")");
            b.set(d, v);
          },
          [b](const Draft& d) { return b.get(d); }};
}

/// simulation.integrator: the enum of SimulatorOptions, read and shown as its name.
Key integrator(std::string path, std::string doc) {
  const Binding<std::string> b{
      [](const Draft& d) { return std::string(d.cfg.simulation.integrator == Integrator::kRk4 ? "rk4" : "cvode"); },
      [](Draft& d, const std::string& v) { d.cfg.simulation.integrator = v == "rk4" ? Integrator::kRk4 : Integrator::kCvode; }};
  return one_of(std::move(path), b, "integrator", {"cvode", "rk4"}, std::move(doc));
}

/// Exactly N numbers, each obeying the rule; a refusal names the element: key[i].
template <std::size_t N>
Key numbers(std::string path, Binding<std::array<double, N>> b, Interval each, std::string units, std::string doc) {
  const std::string rule = each.text().empty() ? "" : "each " + each.text();
  return {{path, "list of " + std::to_string(N) + " numbers", std::move(units), "", rule, std::move(doc)},
          [path, b, each](const YAML::Node& n, Draft& d) {
            if (!n.IsSequence() || n.size() != N)
              throw ConfigError(path, "must be a list of exactly " + std::to_string(N) + " numbers" +
                                          (n.IsSequence() ? " (got " + std::to_string(n.size()) + ")" : ""));
            std::array<double, N> v{};
            for (std::size_t i = 0; i < N; ++i) {
              const std::string where = path + "[" + std::to_string(i) + "]";
              v[i] = to_number(n[i], where);
              require(each, v[i], where);
            }
            b.set(d, v);
          },
          [b](const Draft& d) { return list_text(b.get(d), text_of); }};
}

/// Empty, or exactly six poles, each a number or [re, im], each with Re < 0; a refusal names
/// the pole: key[i].
Key poles(std::string path, Binding<std::vector<std::complex<double>>> b, std::string units, std::string doc) {
  return {{path, "list of poles", std::move(units), "", "empty, or 6 poles (x or [re, im]), each Re < 0", std::move(doc)},
          [path, b](const YAML::Node& n, Draft& d) {
            std::vector<std::complex<double>> v;
            if (!n.IsNull()) {
              if (!n.IsSequence()) throw ConfigError(path, "must be a list of 6 poles");
              for (std::size_t i = 0; i < n.size(); ++i) {
                const std::string where = path + "[" + std::to_string(i) + "]";
                const YAML::Node p = n[i];
                if (p.IsSequence()) {
                  if (p.size() != 2) throw ConfigError(where, "a complex pole is [re, im]");
                  v.emplace_back(to_number(p[0], where), to_number(p[1], where));
                } else {
                  v.emplace_back(to_number(p, where), 0.0);
                }
                if (!(v.back().real() < 0)) refuse(where, "in the open left half-plane (Re < 0)", v.back().real());
              }
              if (!v.empty() && v.size() != 6) throw ConfigError(path, "must hold exactly 6 poles");
            }
            b.set(d, std::move(v));
          },
          [b](const Draft& d) {
            return list_text(b.get(d), [](const std::complex<double>& p) {
              return p.imag() == 0 ? text_of(p.real()) : list_text(std::array{p.real(), p.imag()}, text_of);
            });
          }};
}

/// A list of 1 to max_count distinct positive whole numbers (controller ids, by priority).
Key ids(std::string path, Binding<std::vector<std::uint32_t>> b, std::size_t max_count, std::string doc) {
  return {{path, "list of ids", "", "",
           "1 to " + std::to_string(max_count) + " distinct whole numbers in [1, 4294967295]", std::move(doc)},
          [path, b, max_count](const YAML::Node& n, Draft& d) {
            if (!n.IsSequence() || n.size() == 0 || n.size() > max_count)
              throw ConfigError(path, "must be a list of 1 to " + std::to_string(max_count) + " controller ids");
            std::vector<std::uint32_t> v;
            for (std::size_t i = 0; i < n.size(); ++i) {
              const std::string where = path + "[" + std::to_string(i) + "]";
              const double x = to_number(n[i], where);
              if (x != std::floor(x) || x < 1 || x > 4294967295.0) refuse(where, "a whole number in [1, 4294967295]", x);
              if (std::ranges::find(v, x) != v.end()) throw ConfigError(where, "repeats controller id " + text_of(x));
              v.push_back(static_cast<std::uint32_t>(x));
            }
            b.set(d, std::move(v));
          },
          [b](const Draft& d) { return list_text(b.get(d), [](std::uint32_t x) { return std::to_string(x); }); }};
}

/// True for a dotted-quad IPv4 address ("10.77.0.1").
bool is_ipv4(const std::string& s) {
  in_addr a{};
  return inet_pton(AF_INET, s.c_str(), &a) == 1;
}

/// An IPv4 address, or empty (the profile's own).
Key ipv4(std::string path, Binding<std::string> b, std::string doc) {
  return {{path, "string", "", "", "empty, or an IPv4 address a.b.c.d", std::move(doc)},
          [path, b](const YAML::Node& n, Draft& d) {
            const std::string v = n.IsNull() ? std::string() : to_text(n, path);
            if (!v.empty() && !is_ipv4(v)) throw ConfigError(path, "must be an IPv4 address a.b.c.d (got '" + v + "')");
            b.set(d, v);
          },
          [b](const Draft& d) { return b.get(d); }};
}

/// Empty, or "A:PORT;B:PORT" (ROS_DISCOVERY_SERVER's form): each entry an IPv4 address with an
/// optional port in [1, 65535]; an empty entry keeps a server id unused.
Key servers(std::string path, Binding<std::string> b, std::string doc) {
  return {{path, "string", "", "", "empty, or A:PORT[;B:PORT...] with IPv4 addresses", std::move(doc)},
          [path, b](const YAML::Node& n, Draft& d) {
            const std::string v = n.IsNull() ? std::string() : to_text(n, path);
            std::size_t count = 0;
            std::stringstream entries(v);
            for (std::string entry; std::getline(entries, entry, ';');) {
              if (entry.empty()) continue;
              const std::size_t colon = entry.find(':');
              bool ok = is_ipv4(entry.substr(0, colon));
              if (ok && colon != std::string::npos) {
                const std::string port = entry.substr(colon + 1);
                ok = !port.empty() && port.size() <= 5 && port.find_first_not_of("0123456789") == std::string::npos &&
                     std::stoi(port) >= 1 && std::stoi(port) <= 65535;
              }
              if (!ok) throw ConfigError(path, "entry '" + entry + "' must be an IPv4 address with an optional :port");
              ++count;
            }
            if (!v.empty() && count == 0) throw ConfigError(path, "names no server (got '" + v + "')");
            b.set(d, v);
          },
          [b](const Draft& d) { return b.get(d); }};
}

/// A list of up to max_count distinct IPv4 addresses; a refusal names the element: key[i].
Key ipv4_list(std::string path, Binding<std::vector<std::string>> b, std::size_t max_count, std::string doc) {
  return {{path, "list of addresses", "", "", "0 to " + std::to_string(max_count) + " distinct IPv4 addresses",
           std::move(doc)},
          [path, b, max_count](const YAML::Node& n, Draft& d) {
            std::vector<std::string> v;
            if (!n.IsNull()) {
              if (!n.IsSequence() || n.size() > max_count)
                throw ConfigError(path, "must be a list of 0 to " + std::to_string(max_count) + " IPv4 addresses");
              for (std::size_t i = 0; i < n.size(); ++i) {
                const std::string where = path + "[" + std::to_string(i) + "]";
                const std::string a = to_text(n[i], where);
                if (!is_ipv4(a)) throw ConfigError(where, "must be an IPv4 address a.b.c.d (got '" + a + "')");
                if (std::ranges::find(v, a) != v.end()) throw ConfigError(where, "repeats address " + a);
                v.push_back(a);
              }
            }
            b.set(d, std::move(v));
          },
          [b](const Draft& d) { return list_text(b.get(d), [](const std::string& a) { return a; }); }};
}

/// A key whose default depends on keys declared before it.
Key defaults_to(Key k, std::string default_text, std::function<void(Draft&)> derive) {
  k.info.default_value = std::move(default_text);
  k.derive = std::move(derive);
  return k;
}

// ---------------------------------------------------------------------------------------
// THE TABLE: every key, declared once. Defaults are the structs' member initialisers.

const std::vector<Key>& keys() {
  using C = SegwayConfig;
  using P = SegwayParams;
  using M = MotorParams;
  using N = MotorNameplate;
  using S = SimulatorOptions;
  using L = LoopConfig;
  using V = SupervisorConfig;
  using D = DdsConfig;
  using B = BackendConfig;
  using Ser = SerialConfig;
  using Ctl = ControllerSpec;
  using CS = ControllerServiceConfig;
  // Wheel, link1, ... bind through the plant: cfg(&C::plant, &P::M) is SegwayConfig::plant.M.
  static const std::vector<Key> table = {
      number("plant.wheel.mass", cfg(&C::plant, &P::M), greater(0), "kg", "wheel mass M"),
      number("plant.wheel.radius", cfg(&C::plant, &P::R), greater(0), "m", "wheel radius R"),
      number("plant.wheel.radius_of_gyration", cfg(&C::plant, &P::rho), greater(0), "m", "wheel radius of gyration ρ"),
      number("plant.link1.mass", cfg(&C::plant, &P::m1), greater(0), "kg", "first link mass m1"),
      number("plant.link1.radius_of_gyration", cfg(&C::plant, &P::rho1), greater(0), "m",
             "first link radius of gyration ρ1 about its centre of mass"),
      number("plant.link1.com_distance", cfg(&C::plant, &P::r1), greater(0), "m",
             "OC1: wheel centre to the first link's centre of mass"),
      number("plant.link1.length", cfg(&C::plant, &P::l), greater(0), "m", "OD: length of the first link"),
      number("plant.link2.mass", cfg(&C::plant, &P::m2), greater(0), "kg", "second link mass m2"),
      number("plant.link2.radius_of_gyration", cfg(&C::plant, &P::rho2), greater(0), "m",
             "second link radius of gyration ρ2 about its centre of mass"),
      number("plant.link2.com_distance", cfg(&C::plant, &P::r2), greater(0), "m",
             "DC2: hinge to the second link's centre of mass"),
      number("plant.gravity", cfg(&C::plant, &P::g), greater(0), "m/s²", "gravitational acceleration g"),
      number("plant.spring.stiffness", cfg(&C::plant, &P::c0), at_least(0), "N·m/rad", "inter-link stiffness c0"),
      number("plant.spring.damping", cfg(&C::plant, &P::b0), at_least(0), "N·m·s/rad",
             "inter-link viscous coefficient b0"),
      number("plant.motor.u0", cfg(&C::plant, &P::motor, &M::u0), greater(0), "V", "voltage bound: |u| ≤ u0"),
      number("plant.motor.c_u", cfg(&C::plant, &P::motor, &M::c_u), greater(0), "N·m/V",
             "motor torque per volt: L = c_u·u − c_v(ω1 − ω0)"),
      number("plant.motor.c_v", cfg(&C::plant, &P::motor, &M::c_v), at_least(0), "N·m·s", "back-EMF coefficient"),
      number("plant.motor.nameplate.stall_torque", plate(&N::stall_torque), greater(0), "N·m",
             "instead of u0/c_u/c_v: torque at nominal voltage and zero speed"),
      number("plant.motor.nameplate.rated_torque", plate(&N::rated_torque), at_least(0), "N·m",
             "torque at nominal speed"),
      number("plant.motor.nameplate.nominal_speed", plate(&N::nominal_speed), greater(0), "rad/s", "nominal speed"),
      number("plant.motor.nameplate.nominal_voltage", plate(&N::nominal_voltage), greater(0), "V",
             "nominal voltage (becomes u0)"),

      one_of("controller.law", cfg(&C::controller, &Ctl::law), "law", {"pole_placement", "lqr", "maxdoa"},
             "the control law; its parameters are in the section of the same name"),
      one_of("controller.dispatch", cfg(&C::controller_service, &CS::dispatch), "dispatch", {"waitset", "listener"},
             "waitset: the law runs on a thread the controller owns, woken by a WaitSet; listener: on the Fast "
             "DDS thread that delivers the states, adopted on its first state. Either gets --rt-priority "
             "(SCHED_FIFO, with mlockall) and --cpu"),
      number("controller.spin_us", cfg(&C::controller_service, &CS::spin_us), closed_interval(0, 1000), "µs",
              "waitset: instead of blocking, poll for the next state this long either side of when it is due (a "
              "busy core for 2·spin_us a period; 0: block)"),
      boolean("controller.saturate", cfg(&C::controller, &Ctl::saturate),
              "apply |u| ≤ u0 in the law as well as in the plant"),
      number("controller.pole_placement.lambda0", cfg(&C::controller, &Ctl::pole_placement, &PolePlacementSpec::lambda0),
             greater(0), "1/s", "pole placement: all six poles at −λ0 unless poles is given"),
      poles("controller.pole_placement.poles", cfg(&C::controller, &Ctl::pole_placement, &PolePlacementSpec::poles),
            "1/s", "pole placement: six explicit poles, complex ones as [re, im]"),
      numbers<6>("controller.lqr.q", cfg(&C::controller, &Ctl::lqr, &LqrSpec::q), at_least(0), "",
                 "LQR: diag(Q) over (φ0, φ1, φ2, ω0, ω1, ω2)"),
      number("controller.lqr.r", cfg(&C::controller, &Ctl::lqr, &LqrSpec::r), greater(0), "1/V²", "LQR: weight of u²"),
      number("controller.maxdoa.unstable_rate", cfg(&C::controller, &Ctl::maxdoa, &MaxDoaSpec::unstable_rate),
             greater(0), "1/s", "maxdoa: α, z' = −α z for the unstable modal coordinate while unsaturated"),
      number("controller.maxdoa.wheel_rate", cfg(&C::controller, &Ctl::maxdoa, &MaxDoaSpec::wheel_rate), greater(0),
             "1/s", "maxdoa: ε, the rate given to the wheel's zero mode"),
      number("controller.maxdoa.wheel_authority", cfg(&C::controller, &Ctl::maxdoa, &MaxDoaSpec::wheel_authority),
             open_interval(0, 1), "", "maxdoa: δ, the share of u0 the inner (wheel) loop may use"),
      number("controller.maxdoa.catch_rate", cfg(&C::controller, &Ctl::maxdoa, &MaxDoaSpec::catch_rate), greater(0),
             "1/s",
             "maxdoa, two unstable modes: σ, the slower eigenvalue −σ of the high-gain law that catches a state far "
             "from upright (its gain grows as σ falls; docs/controllers.md)"),

      boolean("controller.rider.online", cfg(&C::controller, &Ctl::rider, &RiderSpec::online),
              "estimate the rider (the upper link's mass m2) from the states and the applied voltages while "
              "balancing, and schedule the law over controller.rider.min_kg..max_kg (docs/controllers.md)"),
      number("controller.rider.min_kg", cfg(&C::controller, &Ctl::rider, &RiderSpec::m2_min), greater(0), "kg",
             "rider online: the lightest rider the schedule covers"),
      number("controller.rider.max_kg", cfg(&C::controller, &Ctl::rider, &RiderSpec::m2_max), greater(0), "kg",
             "rider online: the heaviest rider the schedule covers"),
      number("controller.rider.grid_kg", cfg(&C::controller, &Ctl::rider, &RiderSpec::grid_kg), greater(0), "kg",
             "rider online: the spacing of the laws the schedule blends"),
      number("controller.rider.memory_s", cfg(&C::controller, &Ctl::rider, &RiderSpec::memory_s), greater(0), "s",
             "rider online: the forgetting time constant of the fit"),
      number("controller.rider.max_rate_kg_s", cfg(&C::controller, &Ctl::rider, &RiderSpec::max_rate_kg_s), greater(0),
             "kg/s", "rider online: the fastest the law's rider may change"),
      one_of("controller.rider.estimator", cfg(&C::controller, &Ctl::rider, &RiderSpec::estimator), "rider estimator",
             {"fit", "ekf"},
             "rider online: fit (least squares on the rates' differences: exact states) or ekf (a Kalman filter on "
             "the state and m2 that reads the board's measured channels: states through sensors)"),
      number("controller.rider.ekf_walk_kg", cfg(&C::controller, &Ctl::rider, &RiderSpec::ekf_walk_kg), greater(0),
             "kg/√s", "rider ekf: m2's random walk (larger follows a rider stepping on faster, and noise too)"),
      number("controller.rider.ekf_angle_noise_rad", cfg(&C::controller, &Ctl::rider, &RiderSpec::ekf_angle_noise),
             greater(0), "rad", "rider ekf: the encoders' angles' noise (phi0, phi2)"),
      number("controller.rider.ekf_imu_noise_rad", cfg(&C::controller, &Ctl::rider, &RiderSpec::ekf_imu_noise),
             greater(0), "rad", "rider ekf: the IMU angle's noise (phi1)"),
      number("controller.rider.ekf_gyro_noise_rad_s", cfg(&C::controller, &Ctl::rider, &RiderSpec::ekf_gyro_noise),
             greater(0), "rad/s", "rider ekf: the gyro's noise (omega1)"),
      number("controller.rider.ekf_converged_kg", cfg(&C::controller, &Ctl::rider, &RiderSpec::ekf_converged_kg),
             greater(0), "kg", "rider ekf: converged once m2's standard deviation is below this"),

      number("controller.drive.min_limit_angle_deg", cfg(&C::controller, &Ctl::drive, &DriveSpec::min_limit_angle_deg),
             open_interval(0, 90), "deg",
             "driving: the speed envelope keeps the narrow side's limit angle about the steady motion at least this"),
      number("controller.drive.envelope_fraction", cfg(&C::controller, &Ctl::drive, &DriveSpec::envelope_fraction),
             open_interval(0, 1.000001), "",
             "driving: the speed limit is this share of the speed at which the narrow side reaches min_limit_angle_deg"),
      number("controller.drive.max_accel", cfg(&C::controller, &Ctl::drive, &DriveSpec::max_accel), greater(0), "m/s²",
             "driving: the reference motion's largest acceleration (and the deceleration of a controlled stop)"),
      number("controller.drive.max_jerk", cfg(&C::controller, &Ctl::drive, &DriveSpec::max_jerk), greater(0), "m/s³",
             "driving: the reference's largest jerk (the corners of its S-curve)"),
      number("controller.drive.position_window_m", cfg(&C::controller, &Ctl::drive, &DriveSpec::position_window),
             greater(0), "m",
             "driving at a speed: the reference position is kept this close to the measured one (a speed loop with a "
             "small position memory: no overshoot to catch up a lag, a stop where the profile says)"),
      number("controller.drive.setpoint_timeout_ms", cfg(&C::controller, &Ctl::drive, &DriveSpec::setpoint_timeout_ms),
              closed_interval(2, 10000), "ms",
              "driving: a setpoint older than this is lost and the segway comes to a controlled stop; also the "
              "setpoint topic's deadline"),

      number("simulation.rtol", cfg(&C::simulation, &S::rtol), open_interval(0, 1), "", "CVODE relative tolerance"),
      number("simulation.atol", cfg(&C::simulation, &S::atol), greater(0), "", "CVODE absolute tolerance"),
      integrator("simulation.integrator",
                 "how the plant's simulation steps: cvode (adaptive BDF, the reference) or rk4 (fixed step, cheaper "
                 "at high loop rates; docs/performance.md)"),
      number("simulation.rk4_max_step", cfg(&C::simulation, &S::rk4_max_step), closed_interval(1e-7, 1e-2), "s",
             "rk4: the longest sub-step"),
      number("simulation.initial_state.phi0_deg", degrees(kPhi0), any_value(), "deg", "initial wheel angle φ0"),
      number("simulation.initial_state.phi1_deg", degrees(kPhi1), open_interval(-90, 90), "deg",
             "initial first link angle φ1 from the vertical"),
      number("simulation.initial_state.phi2_deg", degrees(kPhi2), open_interval(-90, 90), "deg",
             "initial second link angle φ2 from the vertical"),
      number("simulation.initial_state.omega0", rate(kOmega0), any_value(), "rad/s", "initial ω0"),
      number("simulation.initial_state.omega1", rate(kOmega1), any_value(), "rad/s", "initial ω1"),
      number("simulation.initial_state.omega2", rate(kOmega2), any_value(), "rad/s", "initial ω2"),

      one_of("plant.backend", cfg(&C::plant_io, &B::backend), "plant backend", {"simulated", "serial"},
             "what segway-plant drives: the CVODE simulation or a motor board on a serial line (docs/hardware.md)"),
      text("plant.serial.device", cfg(&C::plant_io, &B::serial, &Ser::device),
           "the motor board's tty (required with plant.backend serial)"),
      number("plant.serial.baud", cfg(&C::plant_io, &B::serial, &Ser::baud), any_value(), "bit/s",
              "line rate; a sensor frame each period must fit (docs/hardware.md)"),
      number("plant.serial.watchdog_ms", cfg(&C::plant_io, &B::serial, &Ser::watchdog_ms), closed_interval(1, 1000),
              "ms", "the board turns the motor off after this long without a valid command"),
      number("plant.serial.handshake_timeout_ms", cfg(&C::plant_io, &B::serial, &Ser::handshake_timeout_ms),
              closed_interval(1, 60000), "ms", "the board must answer the handshake within this"),
      number("plant.serial.frame_timeout_periods", cfg(&C::plant_io, &B::serial, &Ser::frame_timeout_periods),
              closed_interval(2, 1000), "periods",
              "no sensor frame for this long is a backend fault (a closed line is one at once); the emulator on a "
              "shared machine skips a tick now and then, a board's MCU should not: 2 on hardware"),
      number("plant.serial.rate_bandwidth_hz", cfg(&C::plant_io, &B::serial, &Ser::rate_bandwidth_hz), greater(0), "Hz",
             "bandwidth of the encoder rate estimator (a critically damped tracking loop)"),

      number("loop.period_us", cfg(&C::loop, &L::period_us), closed_interval(100, 1000000), "µs", "control period"),
      defaults_to(number("loop.deadline_us", cfg(&C::loop, &L::deadline_us), any_value(), "µs", "DDS deadline"),
                  "period_us + 2000", [](Draft& d) { d.cfg.loop.deadline_us = d.cfg.loop.period_us + 2000; }),
      number("loop.command_timeout_us", cfg(&C::loop, &L::command_timeout_us), any_value(), "µs",
              "a command answering a state older than this is stale: 0 V"),
      number("loop.max_command_v", cfg(&C::loop, &L::max_command_v), greater(0), "V",
             "a demand beyond this is a fault, rejected (up to it, clamped to u0)"),
      ids("loop.controllers", cfg(&C::loop, &L::controllers), 8,
          "controller ids by priority, the primary first; a command from another id is rejected, and the plant "
          "applies the first listed controller that answers (docs/faults.md)"),
      number("loop.cpu_dma_latency_us", cfg(&C::loop, &L::cpu_dma_latency_us), closed_interval(-1, 100000), "µs",
              "PM QoS: the plant and the controller ask the CPUs to wake within this while they run "
              "(/dev/cpu_dma_latency, 0: no deep idle states); -1: no request"),
      number("loop.failback_states", cfg(&C::loop, &L::failback_states), closed_interval(1, 1000000), "states",
              "a higher-priority controller takes command back after answering this many consecutive states"),

      number("supervisor.margin_degraded", cfg(&C::supervisor, &V::margin_degraded), greater(0), "",
             "controllability margin |e·q| / (u0|β|/λ1) at which RUN becomes DEGRADED"),
      number("supervisor.margin_safe_stop", cfg(&C::supervisor, &V::margin_safe_stop), greater(0), "",
             "margin at which the state cannot be recovered: SAFE_STOP"),
      number("supervisor.command_loss_safe_stop_ms", cfg(&C::supervisor, &V::command_loss_safe_stop_ms), greater(0),
              "ms", "no valid command this long: SAFE_STOP"),
      number("supervisor.status_period_us", cfg(&C::supervisor, &V::status_period_us), at_least(1000), "µs",
              "SafetyStatus publication period"),
      number("supervisor.recovery_horizon_ms", cfg(&C::supervisor, &V::recovery_horizon_ms),
              closed_interval(0, 5000), "ms",
              "beyond margin_safe_stop, SAFE_STOP only if full voltage cannot bring the margin below 0.95 within "
              "this time on the nonlinear model (0: the linear strip alone decides)"),
      number("supervisor.model_uncertainty", cfg(&C::supervisor, &V::model_uncertainty), closed_interval(0, 0.5), "",
             "the plant is not its model: beyond margin_safe_stop the full-voltage test also tries the plants at the "
             "corners of +-this relative error on c_u, c_v, m2 and l, and SAFE_STOP comes only when none recovers "
             "(0: the config's model alone)"),

      number("dds.domain", cfg(&C::dds, &D::domain), closed_interval(0, 232), "", "DDS domain id"),
      text("dds.qos_file", cfg(&C::dds, &D::qos_file), "QoS XML; a relative path is relative to the config file's folder"),
      text("dds.profile", cfg(&C::dds, &D::profile), "QoS/transport profile family in qos_file"),
      boolean("dds.data_sharing", cfg(&C::dds, &D::data_sharing),
              "true: data-sharing where the family's QoS allow; false (default): every endpoint on the family's "
              "transport (UDP: on loopback for default, as configured for udp). Fast DDS 2.9.1 lets a killed "
              "data-sharing peer take the writer's process down (docs/faults.md); docs/performance.md compares them"),
      boolean("dds.housekeeping_normal", cfg(&C::dds, &D::housekeeping_normal),
              "true: a plant or controller started under SCHED_FIFO runs Fast DDS's own threads (timed events, "
              "discovery, receive) at normal scheduling, and only those that deliver the loop's samples real-time: "
              "at 5 kHz 5x fewer missed periods and a quarter less plant CPU here, but discovery at normal priority "
              "made a restarted controller answer in 130 ms, not 40 (docs/performance.md)"),
      boolean("dds.ros2_naming", cfg(&C::dds, &D::ros2_naming),
              "true: topics and types under ROS 2's names (rt/segway/state, segway::msg::dds_::PlantState_) so that "
              "ros2 topic list/echo see the loop (the interface package is idl/ros2/segway); every participant of a "
              "loop must agree (docs/observability.md)"),
      ipv4("dds.address", cfg(&C::dds, &D::address),
           "this host's address: the profile's UDP transports bind to it and announce it (empty: the profile's, "
           "127.0.0.1 for udp; docs/deployment.md)"),
      ipv4_list("dds.peers", cfg(&C::dds, &D::peers), 32,
                "initial peers: the hosts to discover (empty: the profile's; one list for all hosts may name "
                "each host itself)"),
      servers("dds.discovery_server", cfg(&C::dds, &D::discovery_server),
              "Fast DDS discovery servers instead of initial peers, as ROS_DISCOVERY_SERVER: A:PORT[;B:PORT]; "
              "server i is `fastdds discovery -i i -l A -p PORT` (docs/deployment.md)"),
      text("dds.security.pki", cfg(&C::dds, &D::security_pki),
           "DDS Security on: the PKI folder of deploy/security/make-pki.sh (relative: to the config file's folder); "
           "empty: no security (docs/deployment.md)"),
      text("dds.security.identity", cfg(&C::dds, &D::security_identity),
           "the identity in dds.security.pki this service uses (empty: its own, plant, controller or supervisor)"),
  };
  return table;
}

/// A rule across keys: when it does not hold, the refusal names key and reads
/// "must be <rule> (got <got>)", or just the rule when there is no single value to show.
struct CrossRule {
  CrossRuleInfo info;
  std::function<bool(const Draft&)> holds;
  std::function<double(const Draft&)> got;  ///< empty: the refusal is the rule's text alone
};

const std::vector<CrossRule>& cross_rules() {
  static const std::vector<CrossRule> rules = {
      {{"plant.motor", "give either nameplate or u0/c_u/c_v, not both"},
       [](const Draft& d) {
         return !(d.has("plant.motor.nameplate") &&
                  (d.has("plant.motor.u0") || d.has("plant.motor.c_u") || d.has("plant.motor.c_v")));
       },
       {}},
      {{"plant.motor.nameplate.rated_torque", "<= stall_torque"},
       [](const Draft& d) { return d.nameplate.rated_torque <= d.nameplate.stall_torque; },
       [](const Draft& d) { return d.nameplate.rated_torque; }},
      // Fast DDS 2.9 truncates deadlines to whole ms: one of ≤ 1 ms fires continuously and one
      // equal to the period reports false misses.
      {{"loop.deadline_us", ">= period_us + 1000 and > 1000 (Fast DDS truncates deadlines to whole ms)"},
       [](const Draft& d) {
         const LoopConfig& l = d.cfg.loop;
         return l.deadline_us >= l.period_us + 1000 && l.deadline_us > 1000;
       },
       [](const Draft& d) { return d.cfg.loop.deadline_us; }},
      {{"loop.command_timeout_us", ">= period_us"},
       [](const Draft& d) { return d.cfg.loop.command_timeout_us >= d.cfg.loop.period_us; },
       [](const Draft& d) { return d.cfg.loop.command_timeout_us; }},
      {{"controller.rider.max_kg", "> min_kg, with grid_kg no wider than the range"},
       [](const Draft& d) {
         const auto& r = d.cfg.controller.rider;
         return r.m2_max > r.m2_min && r.grid_kg <= r.m2_max - r.m2_min;
       },
       [](const Draft& d) { return d.cfg.controller.rider.m2_max; }},
      {{"plant.serial.device", "set when plant.backend is serial"},
       [](const Draft& d) { return d.cfg.plant_io.backend != "serial" || !d.cfg.plant_io.serial.device.empty(); },
       {}},
      {{"plant.serial.baud", "a standard rate: 9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, "
                             "921600, 1000000, 1152000, 1500000, 2000000, 3000000 or 4000000"},
       [](const Draft& d) {
         constexpr int kRates[] = {9600,    19200,   38400,   57600,   115200,  230400,  460800,  500000,
                                   576000,  921600,  1000000, 1152000, 1500000, 2000000, 3000000, 4000000};
         return std::ranges::find(kRates, d.cfg.plant_io.serial.baud) != std::end(kRates);
       },
       [](const Draft& d) { return d.cfg.plant_io.serial.baud; }},
      {{"plant.serial.watchdog_ms", ">= 2 control periods (period_us / 500)"},
       [](const Draft& d) { return d.cfg.plant_io.serial.watchdog_ms * 1000 >= 2 * d.cfg.loop.period_us; },
       [](const Draft& d) { return d.cfg.plant_io.serial.watchdog_ms; }},
      {{"dds.peers", "not empty when dds.address is set (a host on its own address finds nobody on loopback)"},
       [](const Draft& d) { return d.cfg.dds.address.empty() || !d.cfg.dds.peers.empty(); },
       {}},
      {{"supervisor.margin_degraded", "in (0, margin_safe_stop]"},
       [](const Draft& d) {
         const SupervisorConfig& s = d.cfg.supervisor;
         return s.margin_degraded > 0 && s.margin_degraded <= s.margin_safe_stop;
       },
       [](const Draft& d) { return d.cfg.supervisor.margin_degraded; }},
  };
  return rules;
}

// ---------------------------------------------------------------------------------------
// The reader, from the table.

const std::map<std::string, const Key*>& keys_by_path() {
  static const std::map<std::string, const Key*> index = [] {
    std::map<std::string, const Key*> m;
    for (const Key& k : keys()) m.emplace(k.info.path, &k);
    return m;
  }();
  return index;
}

/// Every proper dotted prefix of a declared key: the maps a config may contain.
const std::set<std::string>& sections() {
  static const std::set<std::string> all = [] {
    std::set<std::string> s;
    for (const Key& k : keys())
      for (auto dot = k.info.path.find('.'); dot != std::string::npos; dot = k.info.path.find('.', dot + 1))
        s.insert(k.info.path.substr(0, dot));
    return s;
  }();
  return all;
}

/// Walks a map of the YAML tree: records what is given, collects the keys' nodes, refuses
/// what is not declared.
void walk(const YAML::Node& map, const std::string& path, Draft& d, std::map<std::string, YAML::Node>& values) {
  for (const auto& kv : map) {
    if (!kv.first.IsScalar() || kv.first.Scalar().empty())
      throw ConfigError(path.empty() ? "<root>" : path, "has an empty or non-scalar key");
    const std::string name = kv.first.as<std::string>();
    const std::string full = path.empty() ? name : path + "." + name;
    if (keys_by_path().count(full)) {
      values[full] = kv.second;
    } else if (sections().count(full)) {
      if (!kv.second.IsNull() && !kv.second.IsMap()) throw ConfigError(full, "must be a map");
      if (kv.second.IsMap()) walk(kv.second, full, d, values);
    } else {
      throw ConfigError(full, "unknown key");
    }
    d.given.insert(full);
  }
}

/// What the table cannot say: the nameplate becomes the motor. Its rules are declared above,
/// so motor_from_nameplate and validate() do not refuse here; if they ever do, their own
/// message is passed on under the section's name.
void finish(Draft& d) {
  try {
    if (d.has("plant.motor.nameplate")) d.cfg.plant.motor = motor_from_nameplate(d.nameplate);
  } catch (const std::invalid_argument& e) {
    throw ConfigError("plant.motor.nameplate", e.what());
  }
  try {
    validate(d.cfg.plant);
  } catch (const std::invalid_argument& e) {
    throw ConfigError("plant", e.what());
  }
}

SegwayConfig read_all(const YAML::Node& root) {
  Draft d;
  std::map<std::string, YAML::Node> values;
  walk(root, "", d, values);
  for (const Key& k : keys()) {
    const auto it = values.find(k.info.path);
    if (it != values.end())
      k.read(it->second, d);
    else if (k.derive)
      k.derive(d);
  }
  for (const CrossRule& r : cross_rules()) {
    if (r.holds(d)) continue;
    if (r.got) refuse(r.info.key, r.info.rule, r.got(d));
    throw ConfigError(r.info.key, r.info.rule);
  }
  finish(d);
  return d.cfg;
}

}  // namespace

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

std::vector<KeyInfo> declared_keys() {
  const Draft defaults;
  std::vector<KeyInfo> out;
  for (const Key& k : keys()) {
    KeyInfo info = k.info;
    if (info.default_value.empty()) info.default_value = k.value_text(defaults);
    out.push_back(std::move(info));
  }
  return out;
}

std::string model_digest_text(const SegwayConfig& c) {
  Draft d;
  d.cfg = c;
  std::string text;
  for (const Key& k : keys()) {
    const std::string& p = k.info.path;
    const bool model = p.rfind("plant.", 0) == 0 && p != "plant.backend" && p.rfind("plant.serial.", 0) != 0 &&
                       p.rfind("plant.motor.nameplate.", 0) != 0;
    if (!model && p.rfind("loop.", 0) != 0) continue;
    text += p + "=" + k.value_text(d) + "\n";
  }
  return text;
}

std::uint64_t model_digest(const SegwayConfig& c) {
  std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a 64
  for (const char ch : model_digest_text(c)) {
    h ^= static_cast<unsigned char>(ch);
    h *= 0x100000001b3ULL;
  }
  return h == 0 ? 1 : h;
}

std::string digest_hex(std::uint64_t d) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(d));
  return buf;
}

std::vector<CrossRuleInfo> cross_key_rules() {
  std::vector<CrossRuleInfo> out;
  for (const CrossRule& r : cross_rules()) out.push_back(r.info);
  return out;
}

/// Refuses input the YAML parser would recurse on without bound (yaml-cpp has no depth
/// limit: a deeply nested input overflows the stack) or that is too large to be a config.
void check_shape(const std::string& text) {
  constexpr std::size_t kMaxBytes = 1 << 20;
  constexpr int kMaxDepth = 64, kMaxIndent = 256;
  if (text.size() > kMaxBytes) throw ConfigError("<file>", "larger than 1 MiB: not a config");
  int depth = 0, indent = 0;
  bool line_start = true;
  for (const char ch : text) {
    if (ch == '\n') {
      line_start = true;
      indent = 0;
      continue;
    }
    if (line_start && (ch == ' ' || ch == '\t')) {
      if (++indent > kMaxIndent) throw ConfigError("<file>", "nested deeper than 256 columns of indentation");
      continue;
    }
    line_start = false;
    if (ch == '[' || ch == '{') {
      if (++depth > kMaxDepth) throw ConfigError("<file>", "nested deeper than 64 brackets");
    } else if ((ch == ']' || ch == '}') && depth > 0) {
      --depth;
    }
  }
}

SegwayConfig parse_config(const std::string& yaml_text, const std::vector<std::string>& overrides) {
  check_shape(yaml_text);
  for (const auto& o : overrides) check_shape(o);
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

SegwayParams load_plant_overrides(const std::string& path, const std::vector<std::string>& overrides,
                                  const std::vector<std::string>& plant_overrides) {
  for (const std::string& s : plant_overrides) {
    const std::string key = s.substr(0, s.find('='));
    if (key.rfind("plant.", 0) != 0 || key.rfind("plant.serial.", 0) == 0 || key == "plant.backend")
      throw std::invalid_argument("--plant-set " + s + ": only the model's plant.* keys (not plant.backend or "
                                  "plant.serial.*); for anything else use --set");
  }
  std::vector<std::string> all = overrides;
  all.insert(all.end(), plant_overrides.begin(), plant_overrides.end());
  return load_config(path, all).plant;
}

SegwayConfig load_config(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path);
  if (!in) throw ConfigError("<file>", "cannot read config file '" + path + "'");
  std::stringstream buffer;
  buffer << in.rdbuf();
  SegwayConfig c = parse_config(buffer.str(), overrides);
  // A relative QoS file is relative to the config file's folder, so any working directory works.
  const std::filesystem::path qos(c.dds.qos_file);
  if (qos.is_relative()) c.dds.qos_file = (std::filesystem::path(path).parent_path() / qos).lexically_normal().string();
  const std::filesystem::path pki(c.dds.security_pki);
  if (!pki.empty() && pki.is_relative())
    c.dds.security_pki = (std::filesystem::path(path).parent_path() / pki).lexically_normal().string();
  return c;
}

}  // namespace segway::config
