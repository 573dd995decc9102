#pragma once
/// @file
/// What the three services share: the standard options (--config, --domain, --qos-profile,
/// --log-level, --events, ...), config loading with exit code 2 on refusal, logging set-up,
/// signal handling for a clean shutdown, and a small JSON writer for summaries.

#include <atomic>
#include <csignal>
#include <functional>
#include <utility>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "config/config.h"
#include "logging/logging.h"

namespace segway::service {

/// Exit codes of every executable.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;  ///< bad arguments or configuration
inline constexpr int kExitBackendFault = 3;  ///< the plant backend failed (device lost, board refused, solver)

struct StandardOptions {
  std::string config = "deploy/config/segway.yaml";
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

/// CPU time this process used so far, user + system [s] (for the summaries' cpu_seconds).
double process_cpu_seconds();

}  // namespace segway::service
