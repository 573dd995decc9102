#include "identify_cmd.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "control/law_factory.h"
#include "run_file.h"

namespace segway::identify {

namespace {

using nlohmann::json;

json to_json(const std::vector<Parameter>& ps) {
  json a = json::array();
  for (const auto& p : ps)
    a.push_back({{"name", p.name},
                 {"key", p.key},
                 {"value", std::isfinite(p.value) ? json(p.value) : json(nullptr)},
                 {"se", std::isfinite(p.se) ? json(p.se) : json(nullptr)},
                 {"prior", p.prior},
                 {"identified", p.identified}});
  return a;
}

std::string cell(const Parameter& p) {
  char s[64];
  if (!std::isfinite(p.value)) return "-";
  std::snprintf(s, sizeof s, "%.5g ± %.2g", p.value, p.se);
  return s;
}

void write_identified_config(const std::string& source, const std::string& target, const Result& r,
                             const std::string& run, const config::SegwayConfig& cfg) {
  write_config_from(source, target, cfg, "segway-analysis identify from " + source + " and the run " + run,
                    [&](YAML::Node& root) {
                      char value[64];
                      for (const auto& p : r.physical) {
                        if (!p.identified || !(p.value > 0)) continue;
                        std::snprintf(value, sizeof value, "%.17g", p.value);
                        config::apply_override(root, p.key + "=" + value);
                      }
                      if (root["plant"]["motor"]["nameplate"]) {
                        // The identified c_u and c_v stand in for the nameplate's (the config takes one or the other).
                        const double u0 = root["plant"]["motor"]["nameplate"]["nominal_voltage"].as<double>(r.params.motor.u0);
                        root["plant"]["motor"].remove("nameplate");
                        root["plant"]["motor"]["u0"] = u0;
                        if (!root["plant"]["motor"]["c_u"]) root["plant"]["motor"]["c_u"] = r.params.motor.c_u;
                        if (!root["plant"]["motor"]["c_v"]) root["plant"]["motor"]["c_v"] = r.params.motor.c_v;
                      }
                    });
}

}  // namespace

void write_config_from(const std::string& source, const std::string& target, const config::SegwayConfig& cfg,
                       const std::string& written_by, const std::function<void(YAML::Node&)>& edit) {
  YAML::Node root = YAML::LoadFile(source);
  root["dds"]["qos_file"] = cfg.dds.qos_file;
  if (!cfg.dds.security_pki.empty()) root["dds"]["security_pki"] = cfg.dds.security_pki;
  edit(root);
  std::ofstream out(target);
  if (!out) throw std::runtime_error("cannot write " + target);
  out << "# written by " << written_by << "\n" << root << "\n";
  if (!out) throw std::runtime_error("cannot write " + target);
  std::cerr << "wrote " << target << "\n";
}

void write_json(const std::string& path, const nlohmann::json& j) {
  std::ofstream f(path);
  f << j.dump(2) << "\n";
  if (!f) throw std::runtime_error("cannot write " + path);
}

int cmd_identify(const config::SegwayConfig& cfg, const std::string& config_path, const CommandOptions& o) {
  const Run run = read_run(o.run);
  const Options opt{.min_seconds = o.min_seconds, .cutoff_hz = o.cutoff_hz, .refine = !o.no_refine,
                    .segment_seconds = o.segment_seconds};
  std::fprintf(stderr, "identify %s: %zu samples; stage 1 (linear)%s\n", run.source.c_str(), run.t.size(),
               opt.refine ? ", then stage 2 (output error, Ceres)" : "");
  const auto t0 = std::chrono::steady_clock::now();
  const Result r = identify(run, cfg.plant, opt);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::printf("identify %s: %zu samples over %.3f s (%.0f Hz), %.1f s to fit\n", run.source.c_str(), r.samples,
              r.seconds, 1.0 / r.period, secs);
  std::printf("known (the config's): wheel M = %g kg, R = %g m, rho = %g m; link 1 m1 = %g kg, rho1 = %g m, r1 = %g m, "
              "l = %g m; g = %g m/s^2\n",
              cfg.plant.M, cfg.plant.R, cfg.plant.rho, cfg.plant.m1, cfg.plant.rho1, cfg.plant.r1, cfg.plant.l,
              cfg.plant.g);
  std::printf("stage 1: linear least squares, filtered at %g Hz: equation rms %.3g (weighted)\n", opt.cutoff_hz,
              r.equation_rms);
  if (r.refined)
    std::printf("stage 2: output error over %.2g s segments, %d iterations: rms of phi1's error %.4f deg\n",
                opt.segment_seconds, r.iterations, r.phi1_rms_deg);
  std::printf("\n%-6s %-32s %12s %22s %22s  %s\n", "param", "config key", "prior", "stage 1 ± se", "stage 2 ± se",
              "identified");
  for (std::size_t i = 0; i < r.physical.size(); ++i) {
    const auto& p = r.physical[i];
    std::printf("%-6s %-32s %12.5g %22s %22s  %s\n", p.name.c_str(), p.key.c_str(), p.prior, cell(r.linear[i]).c_str(),
                r.refined ? cell(p).c_str() : "-", p.identified ? "yes" : "no");
  }
  std::printf("\nbase parameters (stage 1): the combinations the equations are linear in\n");
  for (const auto& p : r.base)
    std::printf("  %-18s %12.5g  (prior %.5g)%s\n", p.name.c_str(), p.value, p.prior,
                p.identified ? "" : "  not identified from this run");
  for (const auto& n : r.notes) std::printf("note: %s\n", n.c_str());

  json j = {{"run", run.source},
            {"samples", r.samples},
            {"seconds", r.seconds},
            {"fit_seconds", secs},
            {"equation_rms", r.equation_rms},
            {"refined", r.refined},
            {"iterations", r.iterations},
            {"phi1_rms_deg", r.phi1_rms_deg},
            {"base", to_json(r.base)},
            {"linear", to_json(r.linear)},
            {"physical", to_json(r.physical)},
            {"notes", r.notes}};

  if (!o.holdout.empty()) {
    const Run held = read_run(o.holdout);
    check(held, {.min_seconds = o.predict_seconds, .min_voltage_std = 0});
    const auto law = make_control_law(SegwayModel(cfg.plant), cfg.controller);
    const Law closed = [&](const Vector6& x) { return law->voltage(x); };
    // From a moment 0.2 s in (the filter's edge is no concern here; the run's first instant may be a restart).
    std::size_t start = 0;
    while (start + 1 < held.t.size() && held.t[start] < held.t.front() + 0.2) ++start;
    const double identified = prediction_error(r.params, held, start, o.predict_seconds, closed) * kDegPerRad;
    const double prior = prediction_error(cfg.plant, held, start, o.predict_seconds, closed) * kDegPerRad;
    std::printf("\nheld-out run %s: the closed loop's free run over %.3g s from t = %.3f s (the config's law and the "
                "recorded excitation): max |phi1 error| %.3f deg identified, %.3f deg the config's model\n",
                held.source.c_str(), o.predict_seconds, held.t[start], identified, prior);
    j["holdout"] = {{"run", held.source},
                    {"seconds", o.predict_seconds},
                    {"from_t", held.t[start]},
                    {"max_phi1_error_deg", identified},
                    {"prior_max_phi1_error_deg", prior}};
  }
  if (!o.json_file.empty()) write_json(o.json_file, j);
  if (!o.write_config.empty()) write_identified_config(config_path, o.write_config, r, run.source, cfg);
  return 0;
}

}  // namespace segway::identify
