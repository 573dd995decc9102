#pragma once
/// @file
/// segway-analysis identify: the plant's parameters from a recorded run (common/identify).

#include <functional>
#include <string>

#include <nlohmann/json_fwd.hpp>
#include <yaml-cpp/yaml.h>

#include "config/config.h"

namespace segway::identify {

struct CommandOptions {
  std::string run;           ///< a run directory, a telemetry.csv or a run.mcap
  std::string holdout;       ///< another run: the identified model's free-run prediction of it
  double predict_seconds = 2.0;
  std::string write_config;  ///< the config with the identified plant.* written to this file
  std::string json_file;
  bool no_refine = false;
  double cutoff_hz = 20.0;
  double min_seconds = 5.0;
  double segment_seconds = 0.3;
};

/// Writes the config file `source` to `target` with `edit` applied and a first line saying who
/// wrote it from what. Its files stay found: dds.qos_file and dds.security_pki as cfg resolved
/// them (absolute), since a relative path in a config is relative to its own folder.
/// @throws std::runtime_error when target cannot be written.
void write_config_from(const std::string& source, const std::string& target, const config::SegwayConfig& cfg,
                       const std::string& written_by, const std::function<void(YAML::Node&)>& edit);

/// A JSON document written to a file, or refused naming it.
void write_json(const std::string& path, const nlohmann::json& j);

/// Prints the fit (and writes what the options ask). `config_path`: the file cfg came from,
/// which --write-config copies with the identified values in.
int cmd_identify(const config::SegwayConfig& cfg, const std::string& config_path, const CommandOptions& o);

}  // namespace segway::identify
