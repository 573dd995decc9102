// segway-analysis: the paper's results from the command line (linear analysis, Fig. 2-4).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <iomanip>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "studies/basin.h"
#include "studies/robustness.h"
#include "analysis/controllability.h"
#include "analysis/frobenius.h"
#include "config/config.h"
#include "service/service.h"
#include "control/law_factory.h"
#include "control/pole_placement.h"
#include "sim/sampled_loop.h"
#include "studies/domain_search.h"
#include "studies/plant_study.h"
#include "studies/sensor_study.h"
#include "studies/tune.h"
#include "identify_cmd.h"
#ifdef SEGWAY_HAVE_RECORDING
#include "loop/plant_state.h"
#include "recording.h"
#endif

#ifndef SEGWAY_PLOT_SCRIPT
#define SEGWAY_PLOT_SCRIPT "plot_figures.py"
#endif

namespace {

using segway::Vector6;
using segway::kDegPerRad;
using nlohmann::json;

/// What a subcommand has beyond the options every one has.
enum : unsigned { kNoSpring = 1, kController = 2, kPlantSet = 4 };

struct CommonOptions {
  mutable std::string config;  // empty: segway::service::find_config() looks for it (load() sets the one found)
  std::vector<std::string> sets;
  double c0 = NAN, b0 = NAN, u0 = NAN, c_u = NAN, c_v = NAN;
  double lambda0 = NAN;
  std::string controller;  // empty: the config's controller.law
  std::vector<std::string> plant_sets;  // --plant-set: the simulated plant's own plant.* (the law keeps the config's)

  /// A subcommand with the options they all have (--c0 and --b0 unless kNoSpring), and `with`'s.
  CLI::App* subcommand(CLI::App& app, const char* name, const std::string& about, unsigned with = 0) {
    CLI::App* sub = app.add_subcommand(name, about);
    sub->add_option("--config", config, segway::service::config_search_help());
    sub->add_option("--set", sets, "override any config key: key.path=value (repeatable)");
    if (!(with & kNoSpring)) {
      sub->add_option("--c0", c0, "inter-link stiffness [N·m/rad]");
      sub->add_option("--b0", b0, "inter-link damping [N·m·s/rad]");
    }
    sub->add_option("--u0", u0, "voltage bound [V]");
    sub->add_option("--cu", c_u, "motor torque per volt [N·m/V]");
    sub->add_option("--cv", c_v, "back-EMF coefficient [N·m·s]");
    if (with & kController) {
      sub->add_option("--controller", controller,
                      "control law: maxdoa, lqr, pole (= pole_placement); default: the config's controller.law")
          ->check(CLI::IsMember({"maxdoa", "lqr", "pole", "pole_placement"}));
      sub->add_option("--lambda0", lambda0,
                      "pole placement: all six poles at -lambda0 [1/s] (implies --controller pole)");
    }
    if (with & kPlantSet)
      sub->add_option("--plant-set", plant_sets,
                      "simulate a plant that differs from the controller's model: a plant.* key of the plant only "
                      "(key.path=value, repeatable), e.g. plant.link2.mass=60; the law is designed from the config "
                      "with --set, as the controller service designs it");
    return sub;
  }
  /// The plant simulated: the config's model, or with --plant-set on top (after load()).
  segway::SegwayParams plant(const segway::config::SegwayConfig& cfg) const {
    if (plant_sets.empty()) return cfg.plant;
    segway::SegwayParams p = segway::config::load_plant_overrides(config, load_overrides(), plant_sets);
    (void)segway::SegwayModel(p);  // refused here, naming the parameter
    return p;
  }
  segway::config::SegwayConfig load() const {
    config = segway::service::find_config(config);  // the file loaded, for tune --write-config too
    return segway::config::load_config(config, load_overrides());
  }

 private:
  std::vector<std::string> load_overrides() const {
    std::vector<std::string> o = sets;
    auto num = [&](const char* key, double v) {
      if (std::isnan(v)) return;  // not given
      char s[96];
      std::snprintf(s, sizeof s, "%s=%.17g", key, v);
      o.push_back(s);
    };
    num("plant.spring.stiffness", c0);
    num("plant.spring.damping", b0);
    num("plant.motor.u0", u0);
    num("plant.motor.c_u", c_u);
    num("plant.motor.c_v", c_v);
    num("controller.pole_placement.lambda0", lambda0);
    if (!controller.empty()) o.push_back("controller.law=" + segway::canonical_law_name(controller));
    else if (!std::isnan(lambda0)) o.push_back("controller.law=pole_placement");  // --lambda0 names pole placement
    return o;
  }
};

json vec(const Eigen::Ref<const Eigen::VectorXd>& v) { return std::vector<double>(v.data(), v.data() + v.size()); }
json mat(const Eigen::Ref<const Eigen::MatrixXd>& m) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) rows.push_back(vec(m.row(i).transpose()));
  return rows;
}
template <class Complexes>
json cvec(const Complexes& v) {
  json out = json::array();
  for (const auto& z : v) out.push_back({{"re", z.real()}, {"im", z.imag()}});
  return out;
}

std::vector<double> parse_range(const std::string& spec, const char* what) {
  // "a:b:step" or "a,b,c" or "a"
  std::vector<double> out;
  try {
    if (spec.find(':') != std::string::npos) {
      std::vector<double> p;
      std::stringstream ss(spec);
      for (std::string t; std::getline(ss, t, ':');) p.push_back(std::stod(t));
      if (p.size() != 3 || !(p[2] > 0) || p[1] < p[0]) throw std::invalid_argument("range");
      for (double v = p[0]; v <= p[1] + 1e-9 * p[2]; v += p[2]) out.push_back(v);
    } else {
      std::stringstream ss(spec);
      for (std::string t; std::getline(ss, t, ',');) out.push_back(std::stod(t));
    }
  } catch (const std::exception&) {
    throw CLI::ValidationError(what, "expects FROM:TO:STEP or a comma list, got '" + spec + "'");
  }
  if (out.empty()) throw CLI::ValidationError(what, "is empty");
  return out;
}

void run_plot(const std::string& kind, const std::string& csv, const std::string& png, const std::string& extra = "") {
  const char* env = std::getenv("SEGWAY_PLOT_SCRIPT");
  const std::string script = env ? env : SEGWAY_PLOT_SCRIPT;
  const std::string cmd = "/usr/bin/python3 '" + script + "' " + kind + " '" + csv + "' '" + png + "' " + extra;
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("plotting failed: " + cmd);
  std::cerr << "wrote " << png << "\n";
}

/// Where `<<` writes the CSV: the file (--plot alone: PNG.csv beside it), else (no --csv, no --plot) stdout.
class CsvOut {
 public:
  CsvOut(const std::string& csv, const std::string& png) : path_(!csv.empty() ? csv : png.empty() ? "" : png + ".csv") {
    if (!path_.empty()) {
      file_.open(path_);
      if (!file_) throw std::runtime_error("cannot write " + path_);
    }
    stream().precision(10);
  }
  template <class T>
  CsvOut& operator<<(const T& v) {
    stream() << v;
    return *this;
  }
  const std::string& path() const { return path_; }
  void close() {
    if (file_.is_open()) file_.close();
    std::cout.flush();
  }

 private:
  std::ostream& stream() { return path_.empty() ? std::cout : file_; }
  std::string path_;
  std::ofstream file_;
};

/// A short label of the law for plot titles and tables.
std::string law_label(const segway::ControllerSpec& c) {
  std::ostringstream s;
  if (c.law == "pole_placement") s << "pole placement at -" << c.pole_placement.lambda0;
  else if (c.law == "lqr") s << "LQR r=" << c.lqr.r;
  else s << "maxdoa a=" << c.maxdoa.unstable_rate << " e=" << c.maxdoa.wheel_rate << " d=" << c.maxdoa.wheel_authority;
  return s.str();
}

/// The "steady_motion" block of linearize --speed V: u*, and the region's limit angle on each side.
json steady_motion_json(const segway::SegwayParams& p, const segway::ControllabilityRegion& region, double speed) {
  const segway::SteadyMotion m = segway::steady_motion(p, speed);
  const segway::SidedLimitAngles s = segway::sided_limit_angles(region.seen_from(m));
  return {{"speed", speed},
          {"wheel_rate", m.wheel_rate},
          {"bias_voltage", m.bias_voltage},
          {"max_steady_speed", segway::max_steady_speed(p)},
          {"limit_angle_positive_deg", s.positive * kDegPerRad},
          {"limit_angle_negative_deg", s.negative * kDegPerRad},
          {"limit_angle_narrow_deg", s.narrow() * kDegPerRad},
          {"limit_angle_wide_deg", s.wide() * kDegPerRad}};
}

int cmd_linearize(const CommonOptions& c, double speed) {
  const auto cfg = c.load();
  const segway::SegwayModel model(cfg.plant);
  const segway::LinearModel lin = segway::linearize(model);
  const auto ca = segway::analyze_controllability(model);
  json j;
  j["A6"] = mat(lin.A);
  j["B6"] = vec(lin.B);
  j["eigenvalues"] = cvec(ca.eigenvalues);
  j["unstable_count"] = ca.unstable_count;
  const segway::FrobeniusForm f = segway::frobenius_form(lin);
  j["frobenius"] = {{"char_poly_ascending", vec(f.char_poly)}, {"G6", mat(f.G)}, {"D6", mat(f.D)}};
  if (ca.strip) {
    const auto& s = *ca.strip;
    j["lambda1"] = s.lambda1;
    j["e"] = vec(s.e);
    j["beta"] = s.beta;
    j["strip_bound"] = s.bound;
    j["limit_angle_deg"] = s.limit_angle * kDegPerRad;
    j["limit_rate"] = s.limit_rate;
    const Eigen::VectorXd delta = segway::deflate(f.char_poly, s.lambda1);
    j["frobenius"]["delta_ascending"] = vec(delta);  // δ1 … δ5, 1
    const auto stiff = segway::analyze_stiff_limit(cfg.plant);
    const auto rigid = segway::analyze_rigid_pendulum(cfg.plant);
    if (stiff.strip) j["stiff_limit"] = {{"c0", segway::kStiffLimitC0}, {"lambda1", stiff.strip->lambda1},
                                         {"limit_angle_deg", stiff.strip->limit_angle * kDegPerRad}};
    if (rigid.strip) j["rigid_pendulum"] = {{"lambda1", rigid.strip->lambda1},
                                            {"tilt_limit_deg", rigid.strip->limit_angle * kDegPerRad},
                                            {"limit_rate", rigid.strip->limit_rate}};
  } else {
    j["lambda1"] = nullptr;
    j["strip_note"] = ca.reason;
  }
  if (ca.region) {
    const auto& r = *ca.region;
    j["limit_angle_deg"] = r.limit_angle * kDegPerRad;
    j["limit_rate"] = r.limit_rate;
    json reg = {{"modes", r.modes},
                {"unstable_eigenvalues", cvec(r.unstable_eigenvalues)},
                {"limit_angle_deg", r.limit_angle * kDegPerRad},
                {"limit_rate", r.limit_rate},
                {"e1", vec(r.e1)}};
    if (r.modes == 1) {
      reg["bound"] = r.bound;
      reg["area_phi1_omega1"] = nullptr;  // a band: unbounded
      reg["shape"] = "strip |e1.q| < bound";
    } else {
      reg["e2"] = vec(r.e2);
      reg["Lambda"] = mat(r.plane->Lambda());
      reg["b"] = vec(r.plane->b());
      reg["area_z"] = r.plane->area();
      reg["area_phi1_omega1"] = r.area_phi1_omega1;
      reg["complex_pair"] = r.plane->complex_pair();
      reg["boundary_vertices"] = r.plane->boundary().size();
      reg["shape"] = "bounded convex region of z = (e1.q, e2.q), z' = Lambda z + b u, |u| <= u0";
    }
    j["null_controllable_region"] = reg;
    j["bias_voltage"] = 0.0;
    if (speed != 0) {
      // About the steady motion: the same linearisation (the model is exact in ω0), the
      // region seen from it. limit_angle_deg is the narrow side's.
      const json sm = steady_motion_json(cfg.plant, r, speed);
      j["steady_motion"] = sm;
      j["bias_voltage"] = sm["bias_voltage"];
      j["limit_angle_deg"] = sm["limit_angle_narrow_deg"];
      j["limit_angle_positive_deg"] = sm["limit_angle_positive_deg"];
      j["limit_angle_negative_deg"] = sm["limit_angle_negative_deg"];
    }
  } else {
    j["limit_angle_deg"] = nullptr;
    j["null_controllable_region"] = nullptr;
    j["region_note"] = ca.region_reason;
  }
  try {
    const auto law = segway::make_control_law(model, cfg.controller);
    const auto K = segway::linear_gain(*law);
    j["controller"] = {{"law", cfg.controller.law},
                       {"description", segway::describe_law(model, cfg.controller)},
                       {"K", vec(K.transpose())},
                       {"closed_loop_eigenvalues", cvec(segway::closed_loop_eigenvalues(lin, K))}};
  } catch (const std::domain_error& e) {
    j["controller"] = {{"law", cfg.controller.law}, {"refused", e.what()}};
  }
  std::cout << j.dump(2) << "\n";
  return 0;
}

/// `p` with the spring c0, b0.
segway::SegwayParams with_spring(segway::SegwayParams p, double c0, double b0) {
  p.c0 = c0;
  p.b0 = b0;
  return p;
}

/// limit-angle --speed: the limit angle on each side of the steady motion, against its speed.
int cmd_limit_angle_speed(const CommonOptions& c, const std::string& speed_spec, std::string csv, const std::string& png) {
  const auto speeds = parse_range(speed_spec, "--speed");
  const auto cfg = c.load();
  const segway::SegwayModel model(cfg.plant);
  const auto region = segway::region_or_throw(model);
  CsvOut out(csv, png);
  out << "speed,bias_voltage,limit_positive_deg,limit_negative_deg,narrow_deg,wide_deg\n";
  for (double v : speeds) {
    const segway::SteadyMotion m = segway::steady_motion(cfg.plant, v);
    const segway::SidedLimitAngles s = segway::sided_limit_angles(region.seen_from(m));
    out << v << ',' << m.bias_voltage << ',' << s.positive * kDegPerRad << ',' << s.negative * kDegPerRad << ','
        << s.narrow() * kDegPerRad << ',' << s.wide() * kDegPerRad << '\n';
  }
  out.close();
  std::fprintf(stderr, "limit-angle: %d speeds; no steady motion is held beyond %.4f m/s (u* = u0)\n",
               int(speeds.size()), segway::max_steady_speed(cfg.plant));
  if (!png.empty()) run_plot("limit-speed", out.path(), png);
  return 0;
}

int cmd_limit_angle(const CommonOptions& c, const std::string& c0_spec, const std::string& b0_spec, std::string csv,
                    const std::string& png) {
  const auto c0s = parse_range(c0_spec, "--c0");
  const auto b0s = parse_range(b0_spec, "--b0");
  auto cfg = c.load();
  CsvOut out(csv, png);
  // lambda1: the largest unstable eigenvalue (real part); lambda2: the second, or nan with one.
  out << "c0,b0,lambda1,limit_angle_deg,unstable_count,lambda2\n";
  for (double b0 : b0s) {
    for (double c0 : c0s) {
      const auto ca = segway::analyze_controllability(segway::SegwayModel(with_spring(cfg.plant, c0, b0)));
      if (ca.region) {
        const auto& ev = ca.region->unstable_eigenvalues;
        out << c0 << ',' << b0 << ',' << ev.back().real() << ',' << ca.region->limit_angle * kDegPerRad << ','
            << ca.unstable_count << ',';
        if (ev.size() == 2) out << ev.front().real() << '\n';
        else out << "nan\n";
      } else {
        out << c0 << ',' << b0 << ",nan,nan," << ca.unstable_count << ",nan\n";
        std::cerr << "c0=" << c0 << " b0=" << b0 << ": " << ca.region_reason << "\n";
      }
    }
    const auto rigid = segway::analyze_stiff_limit(with_spring(cfg.plant, cfg.plant.c0, b0));
    if (rigid.strip)
      out << "inf," << b0 << ',' << rigid.strip->lambda1 << ',' << rigid.strip->limit_angle * kDegPerRad << ",1,nan\n";
  }
  out.close();
  if (!png.empty()) run_plot("limit-angle", out.path(), png);
  return 0;
}

struct TransientOptions {
  double x0[6] = {0, 12.7, -13.5, 6, 0, 0};  ///< phi0, phi1, phi2 [deg], omega0, omega1, omega2 [rad/s]
  double duration = 10, dt = NAN, output_dt = 0.01;
  bool saturate = false;
  std::string csv, png;
  std::string from;   ///< a recording (run.mcap): start where it starts, overlay it
  std::string epoch;  ///< its plant run (hex), when it holds several
};

/// A recorded run's states by plant time, from its first.
struct Recorded {
  std::vector<double> t;
  std::vector<Vector6> x;
  std::vector<double> u;
};

Recorded load_recorded(const TransientOptions& t) {
#ifdef SEGWAY_HAVE_RECORDING
  std::optional<std::uint64_t> epoch;
  if (!t.epoch.empty()) epoch = std::stoull(t.epoch, nullptr, 16);
  const auto run = segway::recording::load(t.from, epoch);
  Recorded r;
  const double t0 = run.states.front().sim_time();
  for (const auto& s : run.states) {
    r.t.push_back(s.sim_time() - t0);
    r.x.push_back(segway::loop::state_vector(s));
    r.u.push_back(s.applied_voltage());
  }
  return r;
#else
  throw std::invalid_argument("transient --from " + t.from + ": this segway-analysis was built without DDS, "
                              "and reads no recordings (SEGWAY_BUILD_DDS=ON)");
#endif
}

/// Says on stderr which plant parameters differ from the controller's model (--plant-set).
void note_mismatch(const char* what, const CommonOptions& c, const segway::SegwayParams& plant) {
  if (c.plant_sets.empty()) return;
  std::fprintf(stderr, "%s: the plant simulated differs from the controller's model (--plant-set", what);
  for (const auto& s : c.plant_sets) std::fprintf(stderr, " %s", s.c_str());
  std::fprintf(stderr, "): m2 = %g kg, c0 = %g N*m/rad; the law is designed from the config\n", plant.m2, plant.c0);
}

int cmd_transient(const CommonOptions& c, const TransientOptions& topt) {
  auto cfg = c.load();
  TransientOptions t = topt;
  // --from: the model's prediction from the recorded run's first state, under the bound the
  // loop had, for as long as the recording lasts, beside what was recorded.
  Recorded rec;
  if (!t.from.empty()) {
    rec = load_recorded(t);
    for (int i = 0; i < 6; ++i) t.x0[i] = rec.x.front()[i] * (i < 3 ? kDegPerRad : 1.0);
    t.duration = rec.t.back();
    t.saturate = true;
    if (std::isnan(t.dt)) t.output_dt = cfg.loop.period_us * 1e-6;
    std::fprintf(stderr, "transient --from %s: %zu recorded states over %.3f s; the model starts from the first, "
                 "with |u| <= u0 as the loop had it\n", t.from.c_str(), rec.t.size(), t.duration);
  }
  const segway::SegwayModel model(cfg.plant);  // the controller's model: the law is designed from it
  const segway::SegwayModel plant(c.plant(cfg));  // the plant simulated (--plant-set: another one)
  cfg.controller.saturate = t.saturate;
  const auto law = segway::make_control_law(model, cfg.controller);
  note_mismatch("transient", c, plant.params());
  const double dt = std::isnan(t.dt) ? cfg.loop.period_us * 1e-6 : t.dt;
  if (!(dt > 0) || !(t.duration > 0) || !(t.output_dt > 0)) throw CLI::ValidationError("--dt/--duration", "must be > 0");
  Vector6 x0;
  for (int i = 0; i < 6; ++i) x0[i] = t.x0[i] / (i < 3 ? kDegPerRad : 1.0);
  segway::Simulator sim(plant, cfg.simulation);
  sim.reset(0.0, x0);
  CsvOut out(t.csv, t.png);
  out << "t,phi0,phi1_deg,phi2_deg,omega0,omega1,omega2,u";
  if (!rec.t.empty()) out << ",rec_phi0,rec_phi1_deg,rec_phi2_deg,rec_u";
  out << "\n";
  const long every = std::max(1L, std::lround(t.output_dt / dt));
  long k = 0;
  double max_u = 0, max_phi1 = 0;
  std::size_t r = 0;  // the recorded state nearest the sample's time
  double max_dphi1 = 0, at_dphi1 = 0;
  // The plant's bound applies only with --saturate: Fig. 4 is "without the restrictions".
  const auto status = segway::run_sampled_loop(sim, *law, dt, std::lround(t.duration / dt), t.saturate,
                                               [&](const segway::LoopSample& s) {
                                                 max_u = std::max(max_u, std::abs(s.u));
                                                 max_phi1 = std::max(max_phi1, std::abs(s.x[1]));
                                                 bool have_rec = false;
                                                 if (!rec.t.empty()) {
                                                   while (r + 1 < rec.t.size() && rec.t[r + 1] <= s.t + 0.5 * dt) ++r;
                                                   have_rec = std::abs(rec.t[r] - s.t) < 0.5 * dt;
                                                   if (have_rec && std::abs(s.x[1] - rec.x[r][1]) > max_dphi1) {
                                                     max_dphi1 = std::abs(s.x[1] - rec.x[r][1]);
                                                     at_dphi1 = s.t;
                                                   }
                                                 }
                                                 if (k++ % every) return;
                                                 out << s.t << ',' << s.x[0] << ',' << s.x[1] * kDegPerRad << ','
                                                     << s.x[2] * kDegPerRad << ',' << s.x[3] << ',' << s.x[4] << ','
                                                     << s.x[5] << ',' << s.u;
                                                 if (!rec.t.empty()) {
                                                   if (have_rec)
                                                     out << ',' << rec.x[r][0] << ',' << rec.x[r][1] * kDegPerRad << ','
                                                         << rec.x[r][2] * kDegPerRad << ',' << rec.u[r];
                                                   else
                                                     out << ",nan,nan,nan,nan";
                                                 }
                                                 out << '\n';
                                               });
  out.close();
  const Vector6& xf = sim.state();
  std::cerr << "transient: max|u| = " << max_u << " V (u0 = " << cfg.plant.motor.u0 << " V), max|phi1| = "
            << max_phi1 * kDegPerRad << " deg, final phi1 = " << xf[1] * kDegPerRad << " deg, phi2 = " << xf[2] * kDegPerRad
            << " deg, u = " << law->voltage(xf) << " V, final |x| = " << xf.norm()
            << (status == segway::StepStatus::kOk ? "" : " (solver failure)") << "\n";
  if (!rec.t.empty())
    std::fprintf(stderr, "transient --from: the model against the recording: max |dphi1| = %.4f deg (at t = %.3f s)\n",
                 max_dphi1 * kDegPerRad, at_dphi1);
  if (!t.png.empty()) run_plot("transient", out.path(), t.png);
  return status == segway::StepStatus::kOk ? 0 : 1;
}

struct DoaOptions {
  double speed = 0;  ///< about the steady motion at this speed [m/s]
  bool of_domain = false;  ///< doa: also the nonlinear domain on the same grid, and the basin's share of it
  std::string grid = "101x101";
  double horizon = 20;
  std::string phi1_range{}, omega1_range{};  // {}: the grids made by designated initializers leave these out
  int threads = 2;
  std::string csv{}, png{};
};

/// --grid, --horizon, --threads, and (with_output) --phi1-range, --omega1-range, --csv, --plot.
void add_grid_options(CLI::App* app, DoaOptions& d, bool with_output) {
  app->add_option("--grid", d.grid, "NxM grid over (phi1, omega1)")->capture_default_str();
  app->add_option("--horizon", d.horizon, "simulated time per point [s]")->capture_default_str();
  app->add_option("--threads", d.threads, "worker threads")->check(CLI::Range(1, 64))->capture_default_str();
  if (!with_output) return;
  app->add_option("--speed", d.speed,
                  "about the steady motion at this forward speed [m/s]: deviations from it, the region seen from it")
      ->capture_default_str();
  app->add_option("--phi1-range", d.phi1_range, "LO:HI [deg] (default ±1.5 phi1_0)");
  app->add_option("--omega1-range", d.omega1_range, "LO:HI [rad/s] (default ±1.5 omega1_0)");
  app->add_option("--csv", d.csv, "CSV output (default stdout)");
  app->add_option("--plot", d.png, "PNG output");
}

/// The grid of doa/domain/tune: ±1.5 φ1⁰ × ±1.5 ω1⁰ unless ranges are given.
segway::BasinGrid make_grid(const segway::ControllabilityRegion& region, const DoaOptions& d) {
  int n = 0, m = 0;
  if (std::sscanf(d.grid.c_str(), "%dx%d", &n, &m) != 2 || n < 2 || m < 2 || n > 2001 || m > 2001)
    throw CLI::ValidationError("--grid", "expects NxM with 2 <= N, M <= 2001, got '" + d.grid + "'");
  segway::BasinGrid g = segway::BasinGrid::around(region, n, m);
  auto range = [](const std::string& spec, double scale, double& lo, double& hi, const char* what) {
    if (spec.empty()) return;
    if (std::sscanf(spec.c_str(), "%lf:%lf", &lo, &hi) != 2 || !(hi > lo))
      throw CLI::ValidationError(what, "expects LO:HI, got '" + spec + "'");
    lo /= scale;
    hi /= scale;
  };
  range(d.phi1_range, kDegPerRad, g.phi1_min, g.phi1_max, "--phi1-range");
  range(d.omega1_range, 1.0, g.omega1_min, g.omega1_max, "--omega1-range");
  if (!(d.horizon > 0)) throw CLI::ValidationError("--horizon", "must be > 0");
  g.horizon = d.horizon;
  g.threads = d.threads;
  return g;
}

const bool g_tty = isatty(STDERR_FILENO);

/// A progress line on stderr: rewritten in place on a terminal (after `home`), a line each otherwise.
template <class... Args>
void progress(bool last, const char* home, const char* format, Args... args) {
  if (g_tty) std::fputs(home, stderr);
  std::fprintf(stderr, format, args...);
  if (!g_tty || last) std::fputc('\n', stderr);
}

/// Progress on stderr: a live line on a terminal, a line per 10% otherwise.
segway::Progress progress_line(std::string what, std::string unit = "points") {
  auto last_decile = std::make_shared<int>(-1);
  return [=](int done, int total) {
    const int pct = 100 * done / total;
    if (!g_tty && pct / 10 == *last_decile) return;
    *last_decile = pct / 10;
    progress(done == total, "\r", "%s: %d/%d %s (%d%%)", what.c_str(), done, total, unit.c_str(), pct);
  };
}

/// A basin or domain map as CSV, one row per grid point: phi1_deg, omega1, inside_strip, and
/// whether the point succeeds (under the heading `outcome`); closes it.
void write_grid_csv(CsvOut& out, const std::vector<segway::BasinPoint>& points, const char* outcome) {
  out << "phi1_deg,omega1,inside_strip," << outcome << "\n";
  for (const auto& p : points)
    out << p.phi1 * kDegPerRad << ',' << p.omega1 << ',' << int(p.inside_strip) << ','
        << int(p.result == segway::BasinResult::kSuccess) << '\n';
  out.close();
}

/// A finishing law of the domain search that cannot be designed for the plant, named on stderr.
void left_out_note(const std::string& law, const std::string& why) {
  std::fprintf(stderr, "domain: finishing law %s left out: %s\n", law.c_str(), why.c_str());
}

using LawList = std::vector<std::pair<std::string, segway::ControllerSpec>>;

/// The laws the studies compare: the paper's design at -2 and -3, `more` (a law tuned for the
/// plant), then LQR and maxdoa with the config's parameters, saturated.
LawList compared_laws(const segway::ControllerSpec& configured, LawList more = {}) {
  LawList laws = {{"pole_placement -2", segway::pole_placement_spec(2.0)},
                  {"pole_placement -3", segway::pole_placement_spec(3.0)}};
  laws.insert(laws.end(), more.begin(), more.end());
  for (const char* law : {"lqr", "maxdoa"}) {
    segway::ControllerSpec s = configured;
    s.law = law;
    s.saturate = true;
    laws.emplace_back(law, s);
  }
  return laws;
}

/// A study's grid on each plant: the options' size and ranges around that plant's region.
segway::GridOf grid_of(const DoaOptions& d) {
  return [d](const segway::ControllabilityRegion& region) { return make_grid(region, d); };
}

int cmd_doa(const CommonOptions& c, const DoaOptions& d) {
  auto cfg = c.load();
  const segway::SegwayModel design(cfg.plant);  // the controller's model: the law is designed from it
  const segway::SegwayModel model(c.plant(cfg));  // the plant simulated, whose region and domain these are
  if (!c.plant_sets.empty() && d.speed != 0)
    throw CLI::ValidationError("--plant-set", "not with --speed: the steady motion is the plant's own");
  note_mismatch("doa", c, model.params());
  const auto rest = segway::region_or_throw(model);
  const segway::SteadyMotion motion = segway::steady_motion(cfg.plant, d.speed);
  // At speed: deviations from the steady motion, the region seen from it, the law tracking it.
  const auto region = d.speed != 0 ? rest.seen_from(motion) : rest;
  cfg.controller.saturate = true;
  const auto law = segway::tracking_law(design, cfg.controller, motion);
  const segway::BasinGrid g = make_grid(rest, d);  // the window at rest holds the region at every speed
  const auto map = segway::compute_basin(model, *law, region, g, {.rtol = 1e-7, .atol = 1e-9}, progress_line("basin map"));
  CsvOut out(d.csv, d.png);
  write_grid_csv(out, map.points, "success");
  std::printf("law: %s\n", segway::describe_law(design, cfg.controller).c_str());
  if (region.modes == 1)
    std::printf("strip: lambda1 = %.4f 1/s, phi1_0 = %.3f deg, omega1_0 = %.4f rad/s\n",
                region.unstable_eigenvalues[0].real(), region.limit_angle * kDegPerRad, region.limit_rate);
  else
    std::printf("two unstable modes %.4f%+.4fi and %.4f%+.4fi 1/s: null-controllable region phi1_0 = %.3f deg, "
                "omega1_0 = %.4f rad/s, area %.4f rad^2/s in the (phi1, omega1) plane\n",
                region.unstable_eigenvalues[0].real(), region.unstable_eigenvalues[0].imag(),
                region.unstable_eigenvalues[1].real(), region.unstable_eigenvalues[1].imag(), region.limit_angle * kDegPerRad,
                region.limit_rate, region.area_phi1_omega1);
  if (d.speed != 0) {
    const auto sides = segway::sided_limit_angles(region);
    std::printf("steady motion: %.4g m/s (omega0* = %.4f rad/s), u* = %.4f V; limit angle %.3f deg (phi1 > 0) and "
                "%.3f deg (phi1 < 0) about it\n",
                motion.speed, motion.wheel_rate, motion.bias_voltage, sides.positive * kDegPerRad, sides.negative * kDegPerRad);
  }
  std::printf("success: entering V = q'Pq <= %.4g (|phi0| <= 0.05 rad, |phi1|, |phi2| <= 0.1 rad inside), certified "
              "on the nonlinear model with this law (V' < 0 on every sampled level)\n",
              map.success_set.level);
  std::printf("coverage: %d of %d grid points succeed; %d of %d inside %s: coverage = %.4f\n", map.success,
              int(map.points.size()), map.inside_and_success, map.inside_strip,
              region.modes == 1 ? "the strip" : "the two-mode null-controllable region", map.coverage());
  if (d.of_domain) {
    const auto domain = segway::compute_domain_for(model, cfg.controller, region, g, progress_line("domain"), motion, left_out_note);
    std::printf("of domain: %d grid points recoverable (the nonlinear domain's inner estimate); the basin holds %.4f "
                "of them\n",
                domain.recoverable, segway::domain_coverage(map, domain));
  }
  if (!d.png.empty()) {
    std::ostringstream extra;
    extra << "--title 'c0=" << cfg.plant.c0 << ", b0=" << cfg.plant.b0 << ", " << law_label(cfg.controller)
          << ", u0=" << cfg.plant.motor.u0 << " V" << (d.speed != 0 ? ", v=" + std::to_string(d.speed) + " m/s" : "")
          << ", coverage " << map.coverage() << "'";
    run_plot("doa", out.path(), d.png, extra.str());
  }
  return 0;
}

int cmd_domain(const CommonOptions& c, const DoaOptions& d) {
  const auto cfg = c.load();
  const segway::SegwayModel model(cfg.plant);
  const auto rest = segway::region_or_throw(model);
  const segway::SteadyMotion motion = segway::steady_motion(cfg.plant, d.speed);
  const auto region = d.speed != 0 ? rest.seen_from(motion) : rest;
  const segway::BasinGrid g = make_grid(rest, d);
  const auto map = segway::compute_domain_for(model, cfg.controller, region, g, progress_line("domain"), motion, left_out_note);
  if (d.speed != 0)
    std::printf("about the steady motion at %.4g m/s (u* = %.4f V): deviations from it\n", motion.speed,
                motion.bias_voltage);
  CsvOut out(d.csv, d.png);
  write_grid_csv(out, map.points, "recoverable");
  std::printf("%s (%d unstable mode%s): phi1_0 = %.3f deg, omega1_0 = %.4f rad/s, %d grid points inside (area %.4f "
              "rad^2/s on the grid)\n",
              region.modes == 1 ? "strip" : "null-controllable region", region.modes, region.modes == 1 ? "" : "s",
              region.limit_angle * kDegPerRad, region.limit_rate, map.inside_strip, map.inside_strip * g.cell());
  std::printf("nonlinear domain (bang %s for 0..1 s in 20 ms steps, then maxdoa, LQR or pole placement at -2, "
              "those that can be designed): an inner estimate: %d recoverable grid points (area %.4f rad^2/s) = %.4f "
              "of the linear region's; %d of them inside it (%.4f of it), %d outside\n",
              region.modes == 1 ? "u = -u0 sign(e.q) and its opposite"
                                : "u = -u0 sign(grad gauge . b) at q0, its opposite, and re-chosen every step",
              map.recoverable, map.area, double(map.recoverable) / std::max(1, map.inside_strip),
              map.inside_and_recoverable, double(map.inside_and_recoverable) / std::max(1, map.inside_strip),
              map.recoverable - map.inside_and_recoverable);
  if (!d.png.empty()) {
    std::ostringstream extra;
    extra << "--title 'nonlinear controllability domain, c0=" << cfg.plant.c0 << ", b0=" << cfg.plant.b0
          << ", u0=" << cfg.plant.motor.u0 << " V'";
    run_plot("domain", out.path(), d.png, extra.str());
  }
  return 0;
}
struct TuneOptions {
  DoaOptions grid{.grid = "41x41"};
  std::string write_config;
};

/// Writes the config file with controller.law and the law's parameters set to spec's.
void write_tuned_config(const std::string& source, const std::string& target, const segway::ControllerSpec& spec,
                        const segway::config::SegwayConfig& cfg) {
  segway::identify::write_config_from(source, target, cfg, "segway-analysis tune from " + source, [&](YAML::Node& root) {
    YAML::Node c = root["controller"];
    c["law"] = spec.law;
    if (spec.law == "pole_placement") {
      c["pole_placement"]["lambda0"] = spec.pole_placement.lambda0;
      c["pole_placement"]["poles"] = YAML::Node(YAML::NodeType::Sequence);
    } else if (spec.law == "lqr") {
      YAML::Node q(YAML::NodeType::Sequence);
      for (double v : spec.lqr.q) q.push_back(v);
      q.SetStyle(YAML::EmitterStyle::Flow);
      c["lqr"]["q"] = q;
      c["lqr"]["r"] = spec.lqr.r;
    } else {
      c["maxdoa"]["unstable_rate"] = spec.maxdoa.unstable_rate;
      c["maxdoa"]["wheel_rate"] = spec.maxdoa.wheel_rate;
      c["maxdoa"]["wheel_authority"] = spec.maxdoa.wheel_authority;
    }
  });
}

int cmd_tune(const CommonOptions& c, const TuneOptions& t) {
  const auto cfg = c.load();
  const segway::SegwayModel model(cfg.plant);
  const auto region = segway::region_or_throw(model);
  const segway::BasinGrid g = make_grid(region, t.grid);
  const auto r = segway::tune_law(model, cfg.controller, region, g, [&](int done, int total, const segway::TuneResult& best) {
    progress(done >= total, "\r", "tune %s: %d/%d candidates, best coverage %.4f (%s)", cfg.controller.law.c_str(),
             done, total, best.coverage, law_label(best.best).c_str());
  });
  if (r.coverage < 0)
    throw std::runtime_error("no " + cfg.controller.law + " candidate could be designed for this plant (" +
                             std::to_string(region.modes) + " unstable mode" + (region.modes == 1 ? "" : "s") + ")");
  std::printf("tuned %s for c0 = %g, b0 = %g, u0 = %g V on a %dx%d grid: coverage of the strip %.4f\n",
              cfg.controller.law.c_str(), cfg.plant.c0, cfg.plant.b0, cfg.plant.motor.u0, g.n_phi1, g.n_omega1, r.coverage);
  std::printf("  %s\n", segway::describe_law(model, r.best).c_str());
  if (!t.write_config.empty()) write_tuned_config(c.config, t.write_config, r.best, cfg);
  return 0;
}
struct StudyOptions {
  std::string c0 = "100,200,300,400,500", b0 = "5,15,25";
  DoaOptions grid{.grid = "101x101"};
  std::string csv, png;
};

/// The spring study: for each (c0, b0), the strip, the nonlinear domain and every law's basin.
int cmd_spring_study(const CommonOptions& c, const StudyOptions& o) {
  const auto c0s = parse_range(o.c0, "--c0");
  const auto b0s = parse_range(o.b0, "--b0");
  const auto cfg = c.load();
  CsvOut out(o.csv, o.png);
  out << "c0,b0,limit_angle_deg,strip_points,domain_points,domain_area,law,basin_points,coverage_strip,coverage_domain\n";
  std::printf("%6s %4s %8s %7s %8s | %-28s %9s %9s\n", "c0", "b0", "phi1_0", "strip", "domain", "law", "of strip",
              "of domain");
  int done = 0;
  const int total = int(c0s.size() * b0s.size());
  for (double b0 : b0s)
    for (double c0 : c0s) {
      const segway::SegwayModel model(with_spring(cfg.plant, c0, b0));
      const auto region = segway::region_or_throw(model);
      // Beside the compared laws: pole placement tuned for this plant.
      segway::ControllerSpec best_spec = segway::pole_placement_spec(2.0);
      double best = -1;
      for (const auto& cand : segway::tuning_candidates(best_spec)) {
        const double cov = segway::candidate_coverage(model, cand, region, make_grid(region, {.grid = "41x41"}));
        if (cov > best) best = cov, best_spec = cand;
      }
      std::ostringstream name;
      name << "pole_placement tuned -" << best_spec.pole_placement.lambda0;
      const segway::PlantStudy st = segway::study_plant(model, cfg.controller, grid_of(o.grid),
                                                        compared_laws(cfg.controller, {{name.str(), best_spec}}), left_out_note);
      for (const segway::StudyRow& row : st.rows) {
        out << c0 << ',' << b0 << ',' << st.region.limit_angle * kDegPerRad << ',' << st.domain.inside_strip << ','
            << st.domain.recoverable << ',' << st.domain.area << ',' << row.law << ',' << row.basin_points << ','
            << row.coverage_region << ',' << row.coverage_domain << '\n';
        std::printf("%6g %4g %8.3f %7d %8d | %-28s ", c0, b0, st.region.limit_angle * kDegPerRad,
                    st.domain.inside_strip, st.domain.recoverable, row.law.c_str());
        if (row.refused) std::printf("refused: %s\n", row.why.c_str());
        else std::printf("%9.4f %9.4f\n", row.coverage_region, row.coverage_domain);
      }
      std::fflush(stdout);
      ++done;
      progress(done >= total, "\r", "spring study: %d/%d plants", done, total);
    }
  out.close();
  if (!o.png.empty()) run_plot("spring", out.path(), o.png);
  return 0;
}

struct RiderOptions {
  std::string m2 = "30:120:10";
  /// 10 masses in < 3 min on 2 cores. 40 s rather than 20: a second mode near its onset is slow
  /// (0.58 1/s at 60 kg), and at 20 s the domain's estimate itself was still growing there
  /// (docs/paper-reproduction.md); at 60 s every cell is the same as at 40.
  DoaOptions grid{.grid = "25x25", .horizon = 40};
  std::string csv, png;
};

/// The rider study: per rider mass m2 (the upper link), the unstable eigenvalues, the limit
/// angle, the linear region's and the nonlinear domain's area in the (φ1, ω1) plane, and every
/// law's basin as a fraction of both.
int cmd_rider_study(const CommonOptions& c, const RiderOptions& o) {
  const auto m2s = parse_range(o.m2, "--m2");
  for (double m : m2s)
    if (!(m > 0)) throw CLI::ValidationError("--m2", "rider masses must be > 0 kg");
  const auto cfg = c.load();
  const auto t0 = std::chrono::steady_clock::now();
  CsvOut out(o.csv, o.png);
  out << "m2,unstable_count,lambda_a_re,lambda_a_im,lambda_b_re,lambda_b_im,limit_angle_deg,limit_rate,region_area,"
         "grid_phi1_deg,grid_omega1,region_points,region_grid_area,domain_points,domain_area,law,basin_points,"
         "coverage_region,coverage_domain,basin_area,slowest_catch_s,note\n";
  std::printf("%5s %-22s %8s %9s %10s %9s | %-18s %9s %9s %8s\n", "m2", "unstable [1/s]", "phi1_0", "region", "region",
              "domain", "law", "of region", "of domain", "slowest");
  std::printf("%5s %-22s %8s %9s %10s %9s | %-18s %9s %9s %8s\n", "[kg]", "", "[deg]", "exact", "on grid", "on grid",
              "", "", "", "catch [s]");
  int done = 0;
  for (double m2 : m2s) {
    segway::SegwayParams p = cfg.plant;
    p.m2 = m2;
    const segway::SegwayModel model(p);
    const auto ca = segway::analyze_controllability(model);
    if (!ca.region) {
      // Refused (three or more modes, an uncontrollable one): say so, with no numbers.
      out << m2 << ',' << ca.unstable_count << ",nan,nan,nan,nan,nan,nan,nan,nan,nan,0,nan,0,nan,,0,nan,nan,nan,nan,"
          << '"' << ca.region_reason << "\"\n";
      std::printf("%5g refused: %s\n", m2, ca.region_reason.c_str());
      continue;
    }
    const segway::PlantStudy st =
        segway::study_plant(model, cfg.controller, grid_of(o.grid), compared_laws(cfg.controller), left_out_note);
    const auto& ev = st.region.unstable_eigenvalues;
    std::ostringstream evs;
    evs.precision(3);
    for (std::size_t k = 0; k < ev.size(); ++k) {
      evs << (k ? ", " : "") << ev[k].real();
      if (ev[k].imag() != 0) evs << (ev[k].imag() > 0 ? "+" : "") << ev[k].imag() << "i";
    }
    const double region_grid_area = st.domain.inside_strip * st.grid.cell();
    for (const segway::StudyRow& row : st.rows) {
      out << m2 << ',' << st.region.modes << ',' << ev.back().real() << ',' << ev.back().imag() << ',';
      if (ev.size() == 2) out << ev.front().real() << ',' << ev.front().imag() << ',';
      else out << "nan,nan,";
      out << st.region.limit_angle * kDegPerRad << ',' << st.region.limit_rate << ',' << st.region.area_phi1_omega1 << ','
          << st.grid.phi1_max * kDegPerRad << ',' << st.grid.omega1_max << ',' << st.domain.inside_strip << ','
          << region_grid_area << ',' << st.domain.recoverable << ',' << st.domain.area << ',' << row.law << ','
          << row.basin_points << ',' << row.coverage_region << ',' << row.coverage_domain << ','
          << (row.refused ? NAN : row.basin_points * st.grid.cell()) << ',' << row.slowest_catch << ",\""
          << (row.refused ? "refused: " + row.why : "")
          << "\"\n";
      std::printf("%5g %-22s %8.3f %9.3f %10.3f %9.3f | %-18s ", m2, evs.str().c_str(),
                  st.region.limit_angle * kDegPerRad, st.region.area_phi1_omega1, region_grid_area, st.domain.area,
                  row.law.c_str());
      if (!row.refused) std::printf("%9.4f %9.4f %8.2f\n", row.coverage_region, row.coverage_domain, row.slowest_catch);
      else if (row.why.find("exactly one unstable mode") != std::string::npos)
        std::printf("refused: a one-mode law, 2 unstable modes\n");
      else std::printf("refused: %s\n", row.why.c_str());
    }
    std::fflush(stdout);
    ++done;
    progress(done >= int(m2s.size()), "\r", "rider study: %d/%zu masses, %.0f s", done, m2s.size(),
             std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  out.close();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("grid %s over +-1.5 phi1_0 x +-1.5 omega1_0 of each plant, horizon %g s, %d thread(s); region exact: the "
              "area of its whole slice (inf: the one-mode strip is a band); on grid: inside the window. Run time %.1f s\n",
              o.grid.grid.c_str(), o.grid.horizon, o.grid.threads, secs);
  if (!o.png.empty()) run_plot("rider", out.path(), o.png);
  return 0;
}
// ---- sensors: the basin through the board's encoders and IMU (docs/hardware.md) ----
struct SensorsOptions {
  std::string wheel_cpr, imu_noise;  // defaults below (--quick: fewer)
  double rate_noise_factor = 10;
  long joint_cpr = 0;  // 0: 2x the wheel's
  std::string grid;  // default: 15 (--quick: 7)
  double horizon = 20;
  std::uint64_t seed = 1;
  int threads = 2;
  bool quick = false;
  std::string json, csv, png;
};

std::string sensor_board_label(const segway::hw::SensorCell& c) {
  if (c.ideal) return "ideal";
  std::ostringstream s;
  s << c.wheel_counts_per_rev << " cpr, sigma " << c.imu_angle_noise_rad;
  return s.str();
}

int cmd_sensors(const CommonOptions& c, const SensorsOptions& so) {
  using segway::hw::SensorCell;
  auto cfg = c.load();
  const segway::SegwayModel model(cfg.plant);
  const auto ca = segway::analyze_controllability(model);
  if (!ca.strip) throw std::runtime_error("no controllability strip: " + ca.reason);
  const segway::ControllabilityStrip& strip = *ca.strip;
  cfg.controller.saturate = true;
  const auto law = segway::make_control_law(model, cfg.controller);

  segway::hw::SensorSweepOptions o;
  o.wheel_counts_per_rev.clear();
  const std::string wheel_spec = !so.wheel_cpr.empty() ? so.wheel_cpr : so.quick ? "256,1024" : "256,512,1024,4096";
  const std::string noise_spec = !so.imu_noise.empty() ? so.imu_noise : so.quick ? "0,0.03" : "0,0.003,0.01,0.03";
  for (double v : parse_range(wheel_spec, "--wheel-cpr")) {
    if (!(v >= 1 && v <= 2147483647.0) || v != std::floor(v))
      throw CLI::ValidationError("--wheel-cpr", "expects whole counts per revolution in [1, 2^31), got " + std::to_string(v));
    o.wheel_counts_per_rev.push_back(static_cast<std::uint32_t>(v));
  }
  o.imu_angle_noise_rad = parse_range(noise_spec, "--imu-noise");
  for (double v : o.imu_angle_noise_rad)
    if (!(v >= 0 && v < 1)) throw CLI::ValidationError("--imu-noise", "expects sigma in [0, 1) rad, got " + std::to_string(v));
  if (!(so.rate_noise_factor >= 0 && std::isfinite(so.rate_noise_factor)))
    throw CLI::ValidationError("--rate-noise-factor", "must be finite and >= 0");
  o.rate_noise_per_angle = so.rate_noise_factor;
  if (so.joint_cpr < 0 || so.joint_cpr > 2147483647L)
    throw CLI::ValidationError("--joint-cpr", "expects counts per revolution in [1, 2^31), or 0 for 2x the wheel's");
  o.joint_counts_per_rev = static_cast<std::uint32_t>(so.joint_cpr);
  // --grid N (N x N) or NxM; the default sweep is sized for ~3 min on one core, --quick for CI.
  std::string grid = so.grid.empty() ? (so.quick ? "3" : "7") : so.grid;
  if (grid.find('x') == std::string::npos) grid += "x" + grid;
  o.grid = make_grid(segway::ControllabilityRegion::from_strip(strip),  // refuses a bad --grid or --horizon, naming it
                     {.grid = grid, .horizon = so.horizon, .threads = so.threads});
  o.loop.horizon = so.horizon;
  o.loop.fall_angle = o.grid.fall_angle;
  o.loop.period_us = static_cast<std::uint32_t>(cfg.loop.period_us);
  o.loop.bridge.rate_bandwidth_hz = cfg.plant_io.serial.rate_bandwidth_hz;
  o.supply_v = cfg.plant.motor.u0;
  o.sim = {.rtol = 1e-7, .atol = 1e-9};
  o.line_max = o.grid.phi1_max;
  if (so.quick) o.line_step *= 2;  // 4° scan, then the same bisection
  o.seed = so.seed;
  o.threads = so.threads;

  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  std::fprintf(stderr, "sensors: %s, %dx%d grid, %zu wheel resolutions x %zu IMU noise levels + the ideal board\n",
               cfg.controller.law.c_str(), o.grid.n_phi1, o.grid.n_omega1, o.wheel_counts_per_rev.size(),
               o.imu_angle_noise_rad.size());
  const auto sweep = segway::hw::run_sensor_sweep(model, *law, strip, o, [&](const SensorCell& cell, int done, int total) {
    progress(done >= total, "\r\033[K",
             "sensors: %d/%d boards (%s): caught %.3f of the grid, phi1 max %.2f deg, %.0f s", done, total,
             sensor_board_label(cell).c_str(), cell.fraction, cell.phi1_max() * kDegPerRad, elapsed());
  });
  const double seconds = elapsed();

  // The table: the ideal board first, then every cell with its ratio to it.
  std::printf("law: %s\n", segway::describe_law(model, cfg.controller).c_str());
  std::printf("grid: %dx%d over phi1 in [%.2f, %.2f] deg x omega1 in [%.3f, %.3f] rad/s (%d points, %d inside the strip), "
              "horizon %g s, loop %u us, rate bandwidth %g Hz, seed %llu\n",
              o.grid.n_phi1, o.grid.n_omega1, o.grid.phi1_min * kDegPerRad, o.grid.phi1_max * kDegPerRad, o.grid.omega1_min,
              o.grid.omega1_max, sweep.grid_points, sweep.inside_strip, o.loop.horizon, o.loop.period_us,
              o.loop.bridge.rate_bandwidth_hz, static_cast<unsigned long long>(o.seed));
  if (o.joint_counts_per_rev) std::printf("joint encoder %u counts/rev on every board; ", o.joint_counts_per_rev);
  else std::printf("joint encoder %ux the wheel's; ", o.joint_factor);
  std::printf("IMU rate noise = %g/s x the angle noise; phi1 max on omega1 = 0 "
              "(scan %.2f deg, bisected to %.3f deg, min of both signs)\n",
              o.rate_noise_per_angle, o.line_step * kDegPerRad, o.line_resolution * kDegPerRad);
  std::printf("caught: the true state entered the certified set; held: caught, or still upright at the horizon\n");
  std::printf("%10s %10s %10s %10s %7s %8s %8s %7s %12s\n", "wheel cpr", "joint cpr", "sigma rad", "rate rad/s",
              "caught", "of grid", "x ideal", "held", "phi1 max deg");
  auto row = [&](const SensorCell& cell) {
    if (cell.ideal) std::printf("%10s %10s %10s %10s", "ideal", "ideal", "0", "0");
    else std::printf("%10u %10u %10g %10g", cell.wheel_counts_per_rev, cell.joint_counts_per_rev,
                     cell.imu_angle_noise_rad, cell.imu_rate_noise_rad_s);
    std::printf(" %7d %8.3f %8.3f %7d %12.2f\n", cell.caught, cell.fraction, cell.ratio, cell.caught + cell.timeout,
                cell.phi1_max() * kDegPerRad);
  };
  row(sweep.baseline);
  for (const auto& cell : sweep.cells) row(cell);
  std::printf("run time: %.1f s on %d thread(s)\n", seconds, o.threads);
  std::fflush(stdout);

  if (!so.json.empty()) {
    auto cell_json = [](const SensorCell& cell) {
      return json{{"ideal", cell.ideal},
                  {"wheel_counts_per_rev", cell.wheel_counts_per_rev},
                  {"joint_counts_per_rev", cell.joint_counts_per_rev},
                  {"imu_angle_noise_rad", cell.imu_angle_noise_rad},
                  {"imu_rate_noise_rad_s", cell.imu_rate_noise_rad_s},
                  {"caught", cell.caught},
                  {"caught_inside_strip", cell.caught_inside_strip},
                  {"fell", cell.fell},
                  {"timeout", cell.timeout},
                  {"held", cell.caught + cell.timeout},
                  {"solver_failure", cell.solver_failure},
                  {"fraction", cell.fraction},
                  {"ratio_to_ideal", cell.ratio},
                  {"phi1_max_deg", cell.phi1_max() * kDegPerRad},
                  {"phi1_max_pos_deg", cell.phi1_max_pos * kDegPerRad},
                  {"phi1_max_neg_deg", cell.phi1_max_neg * kDegPerRad},
                  {"runs", cell.runs}};
    };
    json j;
    j["law"] = cfg.controller.law;
    j["law_description"] = segway::describe_law(model, cfg.controller);
    j["grid"] = {{"n_phi1", o.grid.n_phi1}, {"n_omega1", o.grid.n_omega1},
                 {"phi1_deg", {o.grid.phi1_min * kDegPerRad, o.grid.phi1_max * kDegPerRad}},
                 {"omega1", {o.grid.omega1_min, o.grid.omega1_max}},
                 {"points", sweep.grid_points}, {"inside_strip", sweep.inside_strip}};
    j["line"] = {{"omega1", 0}, {"step_deg", o.line_step * kDegPerRad}, {"resolution_deg", o.line_resolution * kDegPerRad},
                 {"max_deg", o.line_max * kDegPerRad}};
    j["horizon_s"] = o.loop.horizon;
    j["period_us"] = o.loop.period_us;
    j["rate_bandwidth_hz"] = o.loop.bridge.rate_bandwidth_hz;
    j["joint_factor"] = o.joint_factor;
    j["joint_counts_per_rev"] = o.joint_counts_per_rev;
    j["rate_noise_per_angle"] = o.rate_noise_per_angle;
    j["ideal_counts_per_rev"] = o.ideal_counts_per_rev;
    j["seed"] = o.seed;
    j["threads"] = o.threads;
    j["run_time_s"] = seconds;
    j["baseline"] = cell_json(sweep.baseline);
    j["cells"] = json::array();
    for (const auto& cell : sweep.cells) j["cells"].push_back(cell_json(cell));
    segway::identify::write_json(so.json, j);
    std::cerr << "wrote " << so.json << "\n";
  }
  if (!so.csv.empty() || !so.png.empty()) {
    CsvOut f(so.csv, so.png);
    f << "ideal,wheel_cpr,joint_cpr,imu_noise_rad,imu_rate_noise_rad_s,caught,held,points,fraction,ratio,phi1_max_deg\n";
    auto line = [&](const SensorCell& cell) {
      f << int(cell.ideal) << ',' << cell.wheel_counts_per_rev << ',' << cell.joint_counts_per_rev << ','
        << cell.imu_angle_noise_rad << ',' << cell.imu_rate_noise_rad_s << ',' << cell.caught << ','
        << cell.caught + cell.timeout << ',' << sweep.grid_points << ',' << cell.fraction
        << ',' << cell.ratio << ',' << cell.phi1_max() * kDegPerRad << '\n';
    };
    line(sweep.baseline);
    for (const auto& cell : sweep.cells) line(cell);
    f.close();
    if (!so.png.empty()) {
      std::ostringstream extra;
      extra << "--title '" << law_label(cfg.controller) << ", " << o.grid.n_phi1 << "x" << o.grid.n_omega1
            << " grid, seed " << o.seed << ": ideal board catches " << sweep.baseline.caught << " of "
            << sweep.grid_points << ", phi1 max " << std::fixed << std::setprecision(2)
            << sweep.baseline.phi1_max() * kDegPerRad << " deg'";
      run_plot("sensors", f.path(), so.png, extra.str());
    }
  }
  return 0;
}
struct RobustnessCliOptions {
  double box = 0.05;
  DoaOptions grid{.grid = "41x41"};
  bool no_basin = false;
  double duration = 15;
  std::string csv, json_file;
};

/// The law of the config (designed on its model) on every corner of a box of relative errors.
int cmd_robustness(const CommonOptions& c, const RobustnessCliOptions& o) {
  if (!(o.box > 0 && o.box < 1)) throw CLI::ValidationError("--box", "a fraction in (0, 1), e.g. 0.05 for +-5 %");
  if (!(o.duration > 0)) throw CLI::ValidationError("--duration", "must be > 0");
  auto cfg = c.load();
  const segway::SegwayModel model(cfg.plant);
  cfg.controller.saturate = true;
  const auto law = segway::make_control_law(model, cfg.controller);
  segway::RobustnessOptions ro;
  ro.fraction = o.box;
  ro.period = cfg.loop.period_us * 1e-6;
  ro.duration = o.duration;
  ro.basin = !o.no_basin;
  const auto region = segway::region_or_throw(model);
  ro.grid = make_grid(region, o.grid);
  const auto& params = segway::default_box_parameters();
  std::fprintf(stderr, "robustness: %s on the %d corners of +-%g %% on", law_label(cfg.controller).c_str(),
               1 << params.size(), o.box * 100);
  for (const auto& p : params) std::fprintf(stderr, " %s", p.name);
  std::fprintf(stderr, "\n");
  const auto t0 = std::chrono::steady_clock::now();
  const segway::RobustnessStudy st = segway::study_mismatch_box(model, *law, ro, params, progress_line("robustness", "corners"));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  CsvOut out(o.csv, "");
  out << "corner";
  for (const auto& p : params) out << ',' << p.name;
  out << ",unstable_count,closed_loop_max_real,fell,final_phi1_deg,final_phi2_deg,max_abs_phi1_deg,upright,"
         "basin_points,basin_ratio\n";
  auto row = [&](const segway::CornerResult& r) {
    out << r.index;
    segway::SegwayParams p = r.plant;
    for (const auto& bp : params) out << ',' << bp.of(p);
    out << ',' << r.unstable_count << ',' << r.closed_loop_max_real << ',' << int(r.fell) << ',' << r.final_phi1_deg
        << ',' << r.final_phi2_deg << ',' << r.max_abs_phi1_deg << ',' << int(r.upright) << ',' << r.basin_points << ','
        << (r.index < 0 ? 1.0 : r.basin_ratio) << '\n';
  };
  row(st.nominal);
  for (const auto& r : st.corners) row(r);
  out.close();

  auto corners = [&](auto holds) { return int(std::ranges::count_if(st.corners, holds)); };
  const int one_mode = corners([](const segway::CornerResult& r) { return r.unstable_count == 1; });
  const int stable = corners([](const segway::CornerResult& r) { return r.closed_loop_max_real < 0; });
  const int upright = corners([](const segway::CornerResult& r) { return r.upright; });
  const auto& wt = st.corners[st.worst_final_tilt];
  const double worst_tilt = wt.fell ? INFINITY : std::max(std::abs(wt.final_phi1_deg), std::abs(wt.final_phi2_deg));
  const int n = int(st.corners.size());
  const auto& wc = st.corners[st.worst_closed_loop];
  const auto& wb = st.corners[st.worst_basin];
  std::printf("box: +-%g %% on m2, c0, b0, c_u, c_v, m1, l: %d corners (%.1f s)\n", o.box * 100, n, seconds);
  std::printf("one unstable mode at %d of %d corners; the law's linear closed loop stable at %d (worst max Re = %.4f 1/s, "
              "corner %d)\n", one_mode, n, stable, wc.closed_loop_max_real, wc.index);
  std::printf("Fig. 4 catch (saturated, %g s): upright (|phi1|, |phi2| < %.1f deg at the end) at %d of %d corners; "
              "worst end tilt %.4f deg (corner %d)\n", o.duration, ro.upright_deg, upright, n, worst_tilt,
              st.corners[st.worst_final_tilt].index);
  if (ro.basin)
    std::printf("basin on %s: nominal %d points; worst corner %d: %d points = %.4f of nominal\n", o.grid.grid.c_str(),
                st.nominal.basin_points, wb.index, wb.basin_points, wb.basin_ratio);
  if (!o.json_file.empty())
    segway::identify::write_json(
        o.json_file, {{"box", o.box},
                      {"law", cfg.controller.law},
                      {"grid", ro.basin ? json(o.grid.grid) : json(nullptr)},
                      {"duration_s", o.duration},
                      {"run_time_s", seconds},
                      {"corners", n},
                      {"one_mode", one_mode},
                      {"closed_loop_stable", stable},
                      {"upright", upright},
                      {"worst_closed_loop_max_real", wc.closed_loop_max_real},
                      {"worst_final_tilt_deg", std::isfinite(worst_tilt) ? json(worst_tilt) : json(nullptr)},
                      {"nominal_basin_points", ro.basin ? json(st.nominal.basin_points) : json(nullptr)},
                      {"worst_basin_ratio", ro.basin ? json(wb.basin_ratio) : json(nullptr)}});
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"segway-analysis: the paper's results for the two-link flexible segway"};
  app.require_subcommand(1);
  CommonOptions common;

  auto* lin = common.subcommand(app, "linearize", "A6, B6, eigenvalues, strip, limit angle, controller gain (JSON)",
                                kController);
  bool as_json = true;
  lin->add_flag("--json", as_json, "print JSON (the only format)");
  double lin_speed = 0;
  lin->add_option("--speed", lin_speed, "also about the steady motion at this forward speed [m/s]: bias_voltage, "
                                        "the limit angle on each side (limit_angle_deg: the narrow one)");

  auto* la = common.subcommand(app, "limit-angle", "Fig. 3: limit angle phi1_0 against c0 for several b0", kNoSpring);
  std::string c0_spec = "100:500:10", b0_spec = "5,15,25", speed_spec, la_csv, la_png;
  la->add_option("--c0", c0_spec, "stiffness values FROM:TO:STEP or a comma list [N·m/rad]")->capture_default_str();
  la->add_option("--b0", b0_spec, "damping values, comma separated [N·m·s/rad]")->capture_default_str();
  la->add_option("--speed", speed_spec, "instead of --c0/--b0: the limit angle on each side of the steady motion "
                                        "against its speed, FROM:TO:STEP or a comma list [m/s]");
  la->add_option("--csv", la_csv, "CSV output (default stdout)");
  la->add_option("--plot", la_png, "PNG output");

  auto* tr = common.subcommand(app, "transient", "Fig. 4: nonlinear closed-loop transient (sampled loop, ZOH)",
                               kController | kPlantSet);
  TransientOptions topt;
  tr->add_flag("--saturate", topt.saturate, "apply |u| <= u0 (Fig. 4 is without it)");
  for (int i = 0; i < 6; ++i) {
    const std::string name = (i < 3 ? "phi" : "omega") + std::to_string(i % 3);
    tr->add_option("--" + name, topt.x0[i], "initial " + name + (i < 3 ? " [deg]" : " [rad/s]"))->capture_default_str();
  }
  tr->add_option("--duration", topt.duration, "[s]")->capture_default_str();
  tr->add_option("--dt", topt.dt, "control period [s] (default: loop.period_us)");
  tr->add_option("--output-dt", topt.output_dt, "CSV row spacing [s]")->capture_default_str();
  tr->add_option("--csv", topt.csv, "CSV output (default stdout)");
  tr->add_option("--plot", topt.png, "PNG output");
  tr->add_option("--from", topt.from, "a recording (run.mcap of segway-bridge): start from its first state, run as "
                                      "long as it lasts with |u| <= u0, and overlay it (rec_* columns)");
  tr->add_option("--epoch", topt.epoch, "--from: the plant run (hex) when the recording holds several");

  auto* doa = common.subcommand(app, "doa", "Fig. 2: controllability strip and simulated basin of attraction",
                                kController | kPlantSet);
  DoaOptions dopt;
  add_grid_options(doa, dopt, true);
  doa->add_flag("--of-domain", dopt.of_domain, "also estimate the nonlinear domain on the same grid: the basin's share of it");

  auto* dom = common.subcommand(app, "domain", "the nonlinear controllability domain in the (phi1, omega1) plane");
  DoaOptions domopt;
  add_grid_options(dom, domopt, true);

  auto* tune =
      common.subcommand(app, "tune", "maximise a law's basin coverage of the strip over its parameters", kController);
  TuneOptions tuneopt;
  add_grid_options(tune, tuneopt.grid, false);
  tune->add_option("--write-config", tuneopt.write_config, "write the config with the tuned parameters to FILE");

  auto* study =
      common.subcommand(app, "spring-study", "strip, nonlinear domain and every law's basin over c0 x b0", kNoSpring);
  StudyOptions studyopt;
  study->add_option("--c0", studyopt.c0, "stiffness values FROM:TO:STEP or a comma list [N·m/rad]")->capture_default_str();
  study->add_option("--b0", studyopt.b0, "damping values, comma separated [N·m·s/rad]")->capture_default_str();
  add_grid_options(study, studyopt.grid, false);
  study->add_option("--csv", studyopt.csv, "CSV output (default stdout)");
  study->add_option("--plot", studyopt.png, "PNG output (basin coverage against c0)");

  auto* rider = common.subcommand(app, "rider-study",
                                  "per rider mass m2: unstable modes, limit angle, region, domain, every law's basin");
  RiderOptions rideropt;
  rider->add_option("--m2", rideropt.m2, "rider masses FROM:TO:STEP or a comma list [kg]")->capture_default_str();
  add_grid_options(rider, rideropt.grid, false);
  rider->add_option("--csv", rideropt.csv, "CSV output (default stdout)");
  rider->add_option("--plot", rideropt.png, "PNG output");

  auto* rob = common.subcommand(
      app, "robustness", "one fixed law on every corner of a box of parameter errors (m2, c0, b0, c_u, c_v, m1, l)",
      kController);
  RobustnessCliOptions robopt;
  rob->add_option("--box", robopt.box, "each parameter at (1 +- BOX) x its value, e.g. 0.05 or 0.1")->capture_default_str();
  add_grid_options(rob, robopt.grid, false);
  rob->add_flag("--no-basin", robopt.no_basin, "only the modes, the linear closed loop and the Fig. 4 catch");
  rob->add_option("--duration", robopt.duration, "how long the Fig. 4 catch runs [s]")->capture_default_str();
  rob->add_option("--csv", robopt.csv, "a row per corner (default stdout), the model itself first (corner -1)");
  rob->add_option("--json", robopt.json_file, "the totals and the worst corners as JSON");

  auto* sens = common.subcommand(
      app, "sensors", "the basin through the board's sensors: wheel-encoder resolution x IMU noise", kController);
  SensorsOptions sensopt;
  sens->add_option("--wheel-cpr", sensopt.wheel_cpr, "wheel-encoder counts per wheel revolution, a comma list or FROM:TO:STEP (the joint encoder has 2x; default 256,512,1024,4096, --quick 256,1024)");
  sens->add_option("--imu-noise", sensopt.imu_noise, "IMU angle noise sigma [rad], a comma list or FROM:TO:STEP (default 0,0.003,0.01,0.03, --quick 0,0.03)");
  sens->add_option("--joint-cpr", sensopt.joint_cpr, "joint-encoder counts per revolution for every board (default 0: 2x the wheel's)");
  sens->add_option("--rate-noise-factor", sensopt.rate_noise_factor, "IMU rate noise sigma = this x the angle sigma [1/s]")->capture_default_str();
  sens->add_option("--grid", sensopt.grid, "N (N x N) or NxM grid over (phi1, omega1), the Fig. 2 window (default 7; --quick 3)");
  sens->add_flag("--quick", sensopt.quick, "CI-sized run: 3x3 grid, 2 x 2 boards, 4 deg line scan");
  sens->add_option("--horizon", sensopt.horizon, "simulated time per start [s]")->capture_default_str();
  sens->add_option("--seed", sensopt.seed, "noise seed (every board gets the same streams)")->capture_default_str();
  sens->add_option("--threads", sensopt.threads, "worker threads")->check(CLI::Range(1, 64))->capture_default_str();
  sens->add_option("--json", sensopt.json, "write the sweep as JSON to FILE");
  sens->add_option("--csv", sensopt.csv, "write the table as CSV to FILE");
  sens->add_option("--out,--plot", sensopt.png, "PNG output (heat maps of the ratio to the ideal board and of phi1 max)");

  auto* ident = common.subcommand(app, "identify",
                                  "the plant's parameters from a recorded run (telemetry.csv or run.mcap): the rider, "
                                  "the joint and the motor, with standard errors", kNoSpring);
  segway::identify::CommandOptions idopt;
  ident->add_option("--run", idopt.run, "a run directory (telemetry.csv, else run.mcap), or either file")->required();
  ident->add_option("--holdout", idopt.holdout, "another run: the identified model's free-run prediction of it");
  ident->add_option("--predict-seconds", idopt.predict_seconds, "--holdout: how long the free run is [s]")->capture_default_str();
  ident->add_option("--write-config", idopt.write_config, "write the config with the identified plant.* to FILE");
  ident->add_option("--json", idopt.json_file, "write the fit as JSON to FILE");
  ident->add_flag("--no-refine", idopt.no_refine, "stage 1 only (linear least squares): no output-error refinement");
  ident->add_option("--cutoff", idopt.cutoff_hz, "stage 1's zero-phase low-pass [Hz] (0: none)")->capture_default_str();
  ident->add_option("--min-seconds", idopt.min_seconds, "a shorter run is refused [s]")->capture_default_str();
  ident->add_option("--segment", idopt.segment_seconds, "stage 2's segment length [s]")->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc != 0 && sens->parsed() ? 2 : rc;  // sensors: a bad option value exits 2 (the message names it)
  }
  try {
    if (*lin) return cmd_linearize(common, lin_speed);
    if (*la && !speed_spec.empty()) return cmd_limit_angle_speed(common, speed_spec, la_csv, la_png);
    if (*la) return cmd_limit_angle(common, c0_spec, b0_spec, la_csv, la_png);
    if (*tr) return cmd_transient(common, topt);
    if (*doa) return cmd_doa(common, dopt);
    if (*dom) return cmd_domain(common, domopt);
    if (*tune) return cmd_tune(common, tuneopt);
    if (*study) return cmd_spring_study(common, studyopt);
    if (*rider) return cmd_rider_study(common, rideropt);
    if (*sens) return cmd_sensors(common, sensopt);
    if (*rob) return cmd_robustness(common, robopt);
    if (*ident) return segway::identify::cmd_identify(common.load(), common.config, idopt);  // load() sets config
  } catch (const std::exception& e) {  // a config error, a bad option value or argument: 2; the rest 1
    const bool config = dynamic_cast<const segway::config::ConfigError*>(&e) != nullptr;
    std::cerr << "segway-analysis: " << (config ? "config error: " : "") << e.what() << "\n";
    const bool usage = dynamic_cast<const CLI::ValidationError*>(&e) || dynamic_cast<const std::invalid_argument*>(&e);
    return config || usage ? 2 : 1;
  }
  return 0;
}
