#pragma once
/// @file
/// What the three services share: the standard options (--config, --domain, --qos-profile,
/// --log-level, --events, ...), config loading with exit code 2 on refusal, logging set-up,
/// signal handling for a clean shutdown, and a small JSON writer for summaries.

#include <atomic>
#include <cstdint>
#include <csignal>
#include <functional>
#include <utility>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>

#include "config/config.h"
#include "logging/logging.h"
#include "service/outcome.h"

namespace segway::service {

/// The environment variable that names the config when --config is not given.
inline constexpr const char* kConfigEnv = "SEGWAY_CONFIG";

/// Where an executable finds its config when --config is not given, in this order:
///  1. $SEGWAY_CONFIG (a name that does not exist is refused, not skipped);
///  2. ./deploy/config/segway.yaml (a source checkout as the working directory);
///  3. an executable run from its build tree: deploy/config/segway.yaml of the checkout it was
///     built from;
///  4. the installed config: <root>/etc/segway/segway.yaml, where <root> is the folder that
///     holds opt/segway-rt/bin/ with this executable (/ for the Debian package), else
///     /etc/segway/segway.yaml.
/// The QoS file is the config's dds.qos_file, relative to the config's folder (the
/// installed config names /etc/segway/qos/segway_qos.xml), unless --qos-file is given.
/// `given` is --config (empty: not given). Returns the path to load.
/// @throws std::invalid_argument naming every place looked at when none holds a config.
std::string find_config(const std::string& given);

/// The search order above in one line, for --help texts.
std::string config_search_help();

struct StandardOptions {
  std::string config;  ///< --config; empty: find_config() looks for it
  std::vector<std::string> sets;
  int domain = -1;           ///< -1: from the config
  std::string qos_file;      ///< empty: from the config
  std::string qos_profile;   ///< empty: from the config
  std::string address;       ///< empty: from the config (dds.address)
  std::vector<std::string> peers;  ///< empty: from the config (dds.peers)
  std::string discovery_server;    ///< empty: from the config (dds.discovery_server)
  std::string security_pki;        ///< empty: from the config (dds.security.pki)
  std::string security_identity;   ///< empty: from the config (dds.security.identity)
  std::string log_level = "info";
  std::string log_file;
  std::string events_file;
  std::string summary_file;
};

/// Adds the standard options to app.
void add_standard_options(CLI::App& app, StandardOptions& o);

/// Parses the command line; on --help exits 0, on a bad argument prints why and exits 2.
void parse_or_exit(CLI::App& app, int argc, char** argv);

/// A check of the loaded config that needs more than the config itself (e.g. that the QoS
/// profile exists); throws std::exception with a message naming what is wrong.
using ConfigCheck = std::function<void(const config::SegwayConfig&)>;

/// Loads the config with --set overrides and --domain/--qos-* applied, sets up logging,
/// checks that every output file named on the command line (and `extra_outputs`) can be
/// written, then runs `check`. On any refusal prints "<name>: config error: ..." and exits
/// with kExitUsage.
config::SegwayConfig load_or_exit(const std::string& name, const StandardOptions& o, const ConfigCheck& check = {},
                                  const std::vector<std::pair<std::string, std::string>>& extra_outputs = {});

/// SIGINT/SIGTERM set the flag; SIGUSR1 increments the reset counter (supervisor reset).
void install_signal_handlers();
bool stop_requested();
std::uint64_t reset_requests();

/// Writes text to a file atomically (temp file + rename). @throws std::runtime_error.
void write_file(const std::string& path, const std::string& text);

/// A run that stopped on an error: writes failure_summary(process, result) to summary_file
/// (when one is named; a file that cannot be written is logged, not thrown) and returns the
/// outcome's exit code.
int record_failure(std::string_view process, const std::string& summary_file, const RunResult& result) noexcept;

/// A random 64-bit number naming one run of a stream (a plant run, a supervisor's life, a
/// drive): a restarted process is a new epoch, and its seq 0 is not an old sample.
std::uint64_t random_epoch();

/// CPU time this process used so far, user + system [s] (for the summaries' cpu_seconds).
double process_cpu_seconds();

}  // namespace segway::service
