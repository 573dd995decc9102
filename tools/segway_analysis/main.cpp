// segway-analysis: the paper's results from the command line (linear analysis, Fig. 2-4).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "analysis/basin.h"
#include "analysis/controllability.h"
#include "analysis/frobenius.h"
#include "config/config.h"
#include "control/make_controller.h"
#include "sim/sampled_loop.h"

#ifndef SEGWAY_PLOT_SCRIPT
#define SEGWAY_PLOT_SCRIPT "plot_figures.py"
#endif

namespace {

using segway::Vector6;
using nlohmann::json;
constexpr double kDeg = 180.0 / 3.14159265358979323846;

struct CommonOptions {
  std::string config = "deploy/config/segway.yaml";
  std::vector<std::string> sets;
  double c0 = NAN, b0 = NAN, u0 = NAN, c_u = NAN, c_v = NAN;
  double lambda0 = NAN;
  std::string controller = "pole";

  void add_to(CLI::App* app, bool spring = true) {
    app->add_option("--config", config, "YAML configuration")->capture_default_str();
    app->add_option("--set", sets, "override any config key: key.path=value (repeatable)");
    if (spring) {
      app->add_option("--c0", c0, "inter-link stiffness [N·m/rad]");
      app->add_option("--b0", b0, "inter-link damping [N·m·s/rad]");
    }
    app->add_option("--u0", u0, "voltage bound [V]");
    app->add_option("--cu", c_u, "motor torque per volt [N·m/V]");
    app->add_option("--cv", c_v, "back-EMF coefficient [N·m·s]");
  }
  void add_controller(CLI::App* app) {
    app->add_option("--controller", controller, "control law")->check(CLI::IsMember({"pole"}))->capture_default_str();
    app->add_option("--lambda0", lambda0, "pole placement: all six poles at -lambda0 [1/s]");
  }
  segway::config::SegwayConfig load() const {
    std::vector<std::string> o = sets;
    auto num = [&](const char* key, double v) {
      if (!std::isnan(v)) {
        std::ostringstream s;
        s.precision(17);
        s << key << '=' << v;
        o.push_back(s.str());
      }
    };
    num("plant.spring.stiffness", c0);
    num("plant.spring.damping", b0);
    num("plant.motor.u0", u0);
    num("plant.motor.c_u", c_u);
    num("plant.motor.c_v", c_v);
    num("controller.pole_placement.lambda0", lambda0);
    return segway::config::load_config(config, o);
  }
};

json vec(const Eigen::Ref<const Eigen::VectorXd>& v) { return std::vector<double>(v.data(), v.data() + v.size()); }
json mat(const Eigen::Ref<const Eigen::MatrixXd>& m) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) rows.push_back(vec(m.row(i).transpose()));
  return rows;
}
json cvec(const Eigen::VectorXcd& v) {
  json out = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back({{"re", v[i].real()}, {"im", v[i].imag()}});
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

std::string temp_csv_if_empty(const std::string& csv, const std::string& png) {
  return csv.empty() ? png + ".csv" : csv;
}

/// The CSV destination: the file, or stdout when neither --csv nor --plot is given.
class CsvOut {
 public:
  CsvOut(const std::string& csv, const std::string& png) : path_(csv.empty() && png.empty() ? "" : temp_csv_if_empty(csv, png)) {
    if (!path_.empty()) {
      file_.open(path_);
      if (!file_) throw std::runtime_error("cannot write " + path_);
    }
    stream().precision(10);
  }
  std::ostream& stream() { return path_.empty() ? std::cout : file_; }
  const std::string& path() const { return path_; }
  void close() {
    if (file_.is_open()) file_.close();
    std::cout.flush();
  }

 private:
  std::string path_;
  std::ofstream file_;
};

int cmd_linearize(const CommonOptions& c) {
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
    j["limit_angle_deg"] = s.limit_angle * kDeg;
    j["limit_rate"] = s.limit_rate;
    const Eigen::VectorXd delta = segway::deflate(f.char_poly, s.lambda1);
    j["frobenius"]["delta_ascending"] = vec(delta);  // δ1 … δ5, 1
    const auto stiff = segway::analyze_stiff_limit(cfg.plant);
    const auto rigid = segway::analyze_rigid_pendulum(cfg.plant);
    if (stiff.strip) j["stiff_limit"] = {{"c0", segway::kStiffLimitC0}, {"lambda1", stiff.strip->lambda1},
                                         {"limit_angle_deg", stiff.strip->limit_angle * kDeg}};
    if (rigid.strip) j["rigid_pendulum"] = {{"lambda1", rigid.strip->lambda1},
                                            {"tilt_limit_deg", rigid.strip->limit_angle * kDeg},
                                            {"limit_rate", rigid.strip->limit_rate}};
  } else {
    j["lambda1"] = nullptr;
    j["strip_note"] = ca.reason;
  }
  const auto law = segway::make_pole_placement(model, cfg.controller.pole_placement.lambda0, cfg.controller.pole_placement.poles, cfg.controller.saturate);
  j["controller"] = {{"law", "pole_placement"},
                     {"lambda0", cfg.controller.pole_placement.lambda0},
                     {"K", vec(law.gain().transpose())},
                     {"closed_loop_eigenvalues", cvec(segway::closed_loop_eigenvalues(lin, law.gain()))}};
  std::cout << j.dump(2) << "\n";
  return 0;
}

int cmd_limit_angle(const CommonOptions& c, const std::string& c0_spec, const std::string& b0_spec, std::string csv,
                    const std::string& png) {
  const auto c0s = parse_range(c0_spec, "--c0");
  const auto b0s = parse_range(b0_spec, "--b0");
  auto cfg = c.load();
  CsvOut sink(csv, png);
  std::ostream& out = sink.stream();
  out << "c0,b0,lambda1,limit_angle_deg\n";
  for (double b0 : b0s) {
    for (double c0 : c0s) {
      segway::SegwayParams p = cfg.plant;
      p.c0 = c0;
      p.b0 = b0;
      const auto ca = segway::analyze_controllability(segway::SegwayModel(p));
      if (ca.strip)
        out << c0 << ',' << b0 << ',' << ca.strip->lambda1 << ',' << ca.strip->limit_angle * kDeg << '\n';
      else {
        out << c0 << ',' << b0 << ",nan,nan\n";
        std::cerr << "c0=" << c0 << " b0=" << b0 << ": " << ca.reason << "\n";
      }
    }
    segway::SegwayParams p = cfg.plant;
    p.b0 = b0;
    const auto rigid = segway::analyze_stiff_limit(p);
    if (rigid.strip) out << "inf," << b0 << ',' << rigid.strip->lambda1 << ',' << rigid.strip->limit_angle * kDeg << '\n';
  }
  sink.close();
  if (!png.empty()) run_plot("limit-angle", sink.path(), png);
  return 0;
}

struct TransientOptions {
  double phi0 = 0, phi1 = 12.7, phi2 = -13.5, omega0 = 6, omega1 = 0, omega2 = 0;
  double duration = 10, dt = NAN, output_dt = 0.01;
  bool saturate = false;
  std::string csv, png;
};

int cmd_transient(const CommonOptions& c, const TransientOptions& t) {
  auto cfg = c.load();
  const segway::SegwayModel model(cfg.plant);
  const auto law = segway::make_pole_placement(model, cfg.controller.pole_placement.lambda0, cfg.controller.pole_placement.poles, t.saturate);
  const double dt = std::isnan(t.dt) ? cfg.loop.period_us * 1e-6 : t.dt;
  if (!(dt > 0) || !(t.duration > 0) || !(t.output_dt > 0)) throw CLI::ValidationError("--dt/--duration", "must be > 0");
  Vector6 x0;
  x0 << t.phi0 / kDeg, t.phi1 / kDeg, t.phi2 / kDeg, t.omega0, t.omega1, t.omega2;
  segway::Simulator sim(model, cfg.simulation);
  sim.reset(0.0, x0);
  CsvOut sink(t.csv, t.png);
  std::ostream& out = sink.stream();
  out << "t,phi0,phi1_deg,phi2_deg,omega0,omega1,omega2,u\n";
  const long every = std::max(1L, std::lround(t.output_dt / dt));
  long k = 0;
  double max_u = 0, max_phi1 = 0;
  // The plant's bound applies only with --saturate: Fig. 4 is "without the restrictions".
  const auto status = segway::run_sampled_loop(sim, law, dt, std::lround(t.duration / dt), t.saturate,
                                               [&](const segway::LoopSample& s) {
                                                 max_u = std::max(max_u, std::abs(s.u));
                                                 max_phi1 = std::max(max_phi1, std::abs(s.x[1]));
                                                 if (k++ % every) return;
                                                 out << s.t << ',' << s.x[0] << ',' << s.x[1] * kDeg << ','
                                                     << s.x[2] * kDeg << ',' << s.x[3] << ',' << s.x[4] << ','
                                                     << s.x[5] << ',' << s.u << '\n';
                                               });
  sink.close();
  const Vector6& xf = sim.state();
  std::cerr << "transient: max|u| = " << max_u << " V (u0 = " << cfg.plant.motor.u0 << " V), max|phi1| = "
            << max_phi1 * kDeg << " deg, final |x| = " << xf.norm()
            << (status == segway::StepStatus::kOk ? "" : " (solver failure)") << "\n";
  if (!t.png.empty()) run_plot("transient", sink.path(), t.png);
  return status == segway::StepStatus::kOk ? 0 : 1;
}

struct DoaOptions {
  std::string grid = "101x101";
  double horizon = 20;
  std::string phi1_range, omega1_range;
  int threads = 2;
  std::string csv, png;
};

int cmd_doa(const CommonOptions& c, const DoaOptions& d) {
  auto cfg = c.load();
  const segway::SegwayModel model(cfg.plant);
  const auto ca = segway::analyze_controllability(model);
  if (!ca.strip) throw std::runtime_error("no controllability strip: " + ca.reason);
  const auto& strip = *ca.strip;
  const auto law = segway::make_pole_placement(model, cfg.controller.pole_placement.lambda0, cfg.controller.pole_placement.poles, true);
  segway::BasinGrid g;
  if (std::sscanf(d.grid.c_str(), "%dx%d", &g.n_phi1, &g.n_omega1) != 2 || g.n_phi1 < 2 || g.n_omega1 < 2)
    throw CLI::ValidationError("--grid", "expects NxM with N, M >= 2, got '" + d.grid + "'");
  auto range = [](const std::string& spec, double half, double scale, double& lo, double& hi, const char* what) {
    if (spec.empty()) {
      lo = -half;
      hi = half;
      return;
    }
    if (std::sscanf(spec.c_str(), "%lf:%lf", &lo, &hi) != 2 || !(hi > lo))
      throw CLI::ValidationError(what, "expects LO:HI, got '" + spec + "'");
    lo /= scale;
    hi /= scale;
  };
  range(d.phi1_range, 1.5 * strip.limit_angle, kDeg, g.phi1_min, g.phi1_max, "--phi1-range");
  range(d.omega1_range, 1.5 * strip.limit_rate, 1.0, g.omega1_min, g.omega1_max, "--omega1-range");
  g.horizon = d.horizon;
  g.threads = d.threads;
  // Progress on stderr: a live line on a terminal, a line per 10% otherwise.
  const bool tty = isatty(STDERR_FILENO);
  int last_decile = -1;
  const auto map = segway::compute_basin(model, law, strip, g, {.rtol = 1e-7, .atol = 1e-9}, [&](int done, int total) {
    const int pct = 100 * done / total;
    if (tty) {
      std::fprintf(stderr, "\rbasin map: %d/%d points (%d%%)%s", done, total, pct, done == total ? "\n" : "");
    } else if (pct / 10 != last_decile) {
      last_decile = pct / 10;
      std::fprintf(stderr, "basin map: %d/%d points (%d%%)\n", done, total, pct);
    }
  });
  CsvOut sink(d.csv, d.png);
  std::ostream& out = sink.stream();
  out << "phi1_deg,omega1,inside_strip,success\n";
  for (const auto& p : map.points)
    out << p.phi1 * kDeg << ',' << p.omega1 << ',' << int(p.inside_strip) << ','
        << int(p.result == segway::BasinResult::kSuccess) << '\n';
  sink.close();
  std::printf("strip: lambda1 = %.4f 1/s, phi1_0 = %.3f deg, omega1_0 = %.4f rad/s\n", strip.lambda1,
              strip.limit_angle * kDeg, strip.limit_rate);
  std::printf("success: entering V = q'Pq <= %.4g, certified on the nonlinear model (V' < 0 on every sampled level)\n",
              map.success_set.level);
  std::printf("coverage: %d of %d grid points succeed; %d of %d inside the strip: coverage = %.4f\n", map.success,
              int(map.points.size()), map.inside_and_success, map.inside_strip, map.coverage());
  if (!d.png.empty()) {
    std::ostringstream extra;
    extra << "--title 'c0=" << cfg.plant.c0 << ", b0=" << cfg.plant.b0 << ", pole placement at -"
          << cfg.controller.pole_placement.lambda0 << ", u0=" << cfg.plant.motor.u0 << " V, coverage " << map.coverage() << "'";
    run_plot("doa", sink.path(), d.png, extra.str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"segway-analysis: the paper's results for the two-link flexible segway"};
  app.require_subcommand(1);
  CommonOptions common;

  auto* lin = app.add_subcommand("linearize", "A6, B6, eigenvalues, strip, limit angle, controller gain (JSON)");
  common.add_to(lin);
  common.add_controller(lin);
  bool as_json = true;
  lin->add_flag("--json", as_json, "print JSON (the only format)");

  auto* la = app.add_subcommand("limit-angle", "Fig. 3: limit angle phi1_0 against c0 for several b0");
  common.add_to(la, false);
  std::string c0_spec = "100:500:10", b0_spec = "5,15,25", la_csv, la_png;
  la->add_option("--c0", c0_spec, "stiffness values FROM:TO:STEP or a comma list [N·m/rad]")->capture_default_str();
  la->add_option("--b0", b0_spec, "damping values, comma separated [N·m·s/rad]")->capture_default_str();
  la->add_option("--csv", la_csv, "CSV output (default stdout)");
  la->add_option("--plot", la_png, "PNG output");

  auto* tr = app.add_subcommand("transient", "Fig. 4: nonlinear closed-loop transient (sampled loop, ZOH)");
  common.add_to(tr);
  common.add_controller(tr);
  TransientOptions topt;
  tr->add_flag("--saturate", topt.saturate, "apply |u| <= u0 (Fig. 4 is without it)");
  tr->add_option("--phi0", topt.phi0, "initial phi0 [deg]")->capture_default_str();
  tr->add_option("--phi1", topt.phi1, "initial phi1 [deg]")->capture_default_str();
  tr->add_option("--phi2", topt.phi2, "initial phi2 [deg]")->capture_default_str();
  tr->add_option("--omega0", topt.omega0, "initial omega0 [rad/s]")->capture_default_str();
  tr->add_option("--omega1", topt.omega1, "initial omega1 [rad/s]")->capture_default_str();
  tr->add_option("--omega2", topt.omega2, "initial omega2 [rad/s]")->capture_default_str();
  tr->add_option("--duration", topt.duration, "[s]")->capture_default_str();
  tr->add_option("--dt", topt.dt, "control period [s] (default: loop.period_us)");
  tr->add_option("--output-dt", topt.output_dt, "CSV row spacing [s]")->capture_default_str();
  tr->add_option("--csv", topt.csv, "CSV output (default stdout)");
  tr->add_option("--plot", topt.png, "PNG output");

  auto* doa = app.add_subcommand("doa", "Fig. 2: controllability strip and simulated basin of attraction");
  common.add_to(doa);
  common.add_controller(doa);
  DoaOptions dopt;
  doa->add_option("--grid", dopt.grid, "NxM grid over (phi1, omega1)")->capture_default_str();
  doa->add_option("--horizon", dopt.horizon, "simulated time per point [s]")->capture_default_str();
  doa->add_option("--phi1-range", dopt.phi1_range, "LO:HI [deg] (default ±1.5 phi1_0)");
  doa->add_option("--omega1-range", dopt.omega1_range, "LO:HI [rad/s] (default ±1.5 omega1_0)");
  doa->add_option("--threads", dopt.threads, "worker threads")->check(CLI::Range(1, 64))->capture_default_str();
  doa->add_option("--csv", dopt.csv, "CSV output (default stdout)");
  doa->add_option("--plot", dopt.png, "PNG output");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    if (*lin) return cmd_linearize(common);
    if (*la) return cmd_limit_angle(common, c0_spec, b0_spec, la_csv, la_png);
    if (*tr) return cmd_transient(common, topt);
    if (*doa) return cmd_doa(common, dopt);
  } catch (const segway::config::ConfigError& e) {
    std::cerr << "segway-analysis: config error: " << e.what() << "\n";
    return 2;
  } catch (const CLI::ValidationError& e) {
    std::cerr << "segway-analysis: " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << "segway-analysis: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "segway-analysis: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
