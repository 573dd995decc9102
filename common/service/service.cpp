#include "service/service.h"

#include "service/outcome.h"

#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <stdexcept>

#include <unistd.h>

#include <spdlog/spdlog.h>

namespace segway::service {
namespace {
std::atomic<bool> g_stop{false};
std::atomic<std::uint64_t> g_resets{0};
extern "C" void on_stop_signal(int) { g_stop.store(true); }
extern "C" void on_reset_signal(int) { g_resets.fetch_add(1); }
}  // namespace

std::string config_search_help() {
  return std::string("YAML configuration file (default: $") + kConfigEnv +
         ", else ./deploy/config/segway.yaml, else the checkout of a build-tree executable, else the installed "
         "/etc/segway/segway.yaml)";
}

namespace {
std::filesystem::path executable_dir() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : exe.parent_path();
}

/// True when `inner` is `outer` or inside it (both absolute, normalised).
bool is_within(const std::filesystem::path& inner, const std::filesystem::path& outer) {
  const std::string i = inner.lexically_normal().string(), o = outer.lexically_normal().string();
  return !o.empty() && i.compare(0, o.size(), o) == 0 && (i.size() == o.size() || i[o.size()] == '/' || o.back() == '/');
}
}  // namespace

std::string find_config(const std::string& given) {
  namespace fs = std::filesystem;
  if (!given.empty()) return given;  // load_config names it when it cannot be read
  if (const char* env = std::getenv(kConfigEnv); env != nullptr && *env != '\0') {
    if (!fs::exists(env)) throw std::invalid_argument(std::string("$") + kConfigEnv + ": no config file '" + env + "'");
    return env;
  }
  std::vector<std::string> looked;
  auto found = [&looked](const fs::path& p) {
    looked.push_back(p.string());
    std::error_code ec;
    return fs::is_regular_file(p, ec);
  };
  const fs::path local = "deploy/config/segway.yaml";
  if (found(local)) return local.string();
  const fs::path exe_dir = executable_dir();
#if defined(SEGWAY_BUILD_TREE) && defined(SEGWAY_SOURCE_TREE)
  if (!exe_dir.empty() && is_within(exe_dir, SEGWAY_BUILD_TREE)) {
    if (const fs::path checkout = fs::path(SEGWAY_SOURCE_TREE) / "deploy/config/segway.yaml"; found(checkout))
      return checkout.string();
  }
#endif
  fs::path installed = "/etc/segway/segway.yaml";
#ifdef SEGWAY_INSTALLED_BINDIR
  // <root>/opt/segway-rt/bin/<exe> -> <root>/etc/segway/segway.yaml (root / for the package,
  // a scratch root for `dpkg -x`).
  const fs::path bindir = SEGWAY_INSTALLED_BINDIR;
  const std::vector<fs::path> parts(bindir.begin(), bindir.end());
  fs::path root = exe_dir;
  bool match = !root.empty();
  for (auto it = parts.rbegin(); match && it != parts.rend(); ++it) {
    match = root.filename() == *it;
    root = root.parent_path();
  }
  if (match) installed = root / "etc/segway/segway.yaml";
#endif
  if (found(installed)) return installed.string();
  std::string list;
  for (const auto& l : looked) list += (list.empty() ? "" : ", ") + l;
  throw std::invalid_argument(std::string("no config file: --config not given, $") + kConfigEnv +
                              " not set, and none of " + list + " exists");
}

void add_standard_options(CLI::App& app, StandardOptions& o) {
  app.add_option("--config", o.config, config_search_help());
  app.add_option("--set", o.sets, "override a config key: key.path=value (repeatable)");
  app.add_option("--domain", o.domain, "DDS domain id (default: dds.domain of the config)")->check(CLI::Range(0, 232));
  app.add_option("--qos-file", o.qos_file,
                 "Fast DDS XML profiles (default: dds.qos_file of the config, relative to the config's folder)");
  app.add_option("--qos-profile", o.qos_profile, "profile family in the XML, e.g. default, udp (default: dds.profile)");
  app.add_option("--address", o.address, "this host's IPv4 address for the UDP transports (default: dds.address)");
  app.add_option("--peer", o.peers, "an initial peer's IPv4 address, repeatable (default: dds.peers)");
  app.add_option("--discovery-server", o.discovery_server,
                 "Fast DDS discovery server(s) A:PORT[;B:PORT] instead of initial peers (default: dds.discovery_server)");
  app.add_option("--security-pki", o.security_pki, "DDS Security: the PKI folder (default: dds.security.pki)");
  app.add_option("--security-identity", o.security_identity,
                 "the identity in the PKI folder (default: dds.security.identity, or the service's own)");
  app.add_option("--log-level", o.log_level, "trace, debug, info, warn, error, critical, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
  app.add_option("--log-file", o.log_file, "also write the log to this file");
  app.add_option("--events", o.events_file, "JSON-lines event log (matches, deadline misses, mode changes, rejections)");
  app.add_option("--summary", o.summary_file, "write a JSON summary of the run here at exit");
}

void parse_or_exit(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    std::exit(app.exit(e) == 0 ? kExitOk : kExitUsage);
  }
}

namespace {
/// Refuses an output path whose folder does not exist or cannot be written.
void check_writable(const std::string& option, const std::string& path) {
  if (path.empty()) return;
  const std::filesystem::path p = std::filesystem::absolute(path);
  const std::filesystem::path dir = p.parent_path();
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    throw std::invalid_argument(option + ": folder '" + dir.string() + "' does not exist");
  if (::access(dir.c_str(), W_OK) != 0) throw std::invalid_argument(option + ": cannot write in '" + dir.string() + "'");
  if (std::filesystem::exists(p, ec) && ::access(p.c_str(), W_OK) != 0)
    throw std::invalid_argument(option + ": cannot write '" + p.string() + "'");
}

/// Refuses the start: the message, and a summary that says so where --summary names one (so
/// that no summary of an earlier run is left there to be read as this one's).
[[noreturn]] void refuse(const std::string& name, const std::string& what, const std::string& summary_file) {
  std::cerr << name << ": config error: " << what << "\n";
  if (!summary_file.empty()) {
    const std::string process = name.rfind("segway-", 0) == 0 ? name.substr(7) : name;
    try {
      write_file(summary_file, failure_summary(process, {Outcome::kConfigError, what}));
    } catch (const std::exception&) {
      // an unwritable --summary is itself what was refused
    }
  }
  std::exit(kExitUsage);
}
}  // namespace

config::SegwayConfig load_or_exit(const std::string& name, const StandardOptions& o, const ConfigCheck& check,
                                  const std::vector<std::pair<std::string, std::string>>& extra_outputs) {
  try {
    check_writable("--log-file", o.log_file);
    check_writable("--events", o.events_file);
    check_writable("--summary", o.summary_file);
    for (const auto& [option, path] : extra_outputs) check_writable(option, path);
    logging::setup(name, o.log_level, o.log_file);
  } catch (const std::exception& e) {
    refuse(name, e.what(), o.summary_file);
  }
  config::SegwayConfig cfg;
  try {
    std::vector<std::string> sets = o.sets;
    if (o.domain >= 0) sets.push_back("dds.domain=" + std::to_string(o.domain));
    if (!o.qos_file.empty()) sets.push_back("dds.qos_file=" + std::filesystem::absolute(o.qos_file).string());
    if (!o.qos_profile.empty()) sets.push_back("dds.profile=" + o.qos_profile);
    if (!o.address.empty()) sets.push_back("dds.address=" + o.address);
    if (!o.security_pki.empty())
      sets.push_back("dds.security.pki=\"" + std::filesystem::absolute(o.security_pki).string() + "\"");
    if (!o.security_identity.empty()) sets.push_back("dds.security.identity=\"" + o.security_identity + "\"");
    if (!o.discovery_server.empty()) sets.push_back("dds.discovery_server=\"" + o.discovery_server + "\"");
    if (!o.peers.empty()) {
      std::string list;
      for (const auto& p : o.peers) list += (list.empty() ? "" : ", ") + std::string("\"") + p + "\"";
      sets.push_back("dds.peers=[" + list + "]");
    }
    const std::string path = find_config(o.config);
    spdlog::debug("config: {}", path);
    cfg = config::load_config(path, sets);
    if (check) check(cfg);
  } catch (const std::exception& e) {
    logging::shutdown();
    refuse(name, e.what(), o.summary_file);
  }
  return cfg;
}

int record_failure(std::string_view process, const std::string& summary_file, const RunResult& result) noexcept {
  if (!summary_file.empty()) {
    try {
      write_file(summary_file, failure_summary(process, result));
    } catch (const std::exception& e) {
      spdlog::error("segway-{}: {}", process, e.what());
    }
  }
  return exit_code(result.outcome);
}

std::uint64_t random_epoch() {
  std::random_device rd;
  return (std::uint64_t{rd()} << 32) ^ rd();
}

double process_cpu_seconds() {
  rusage r{};
  getrusage(RUSAGE_SELF, &r);
  auto sec = [](const timeval& t) { return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_usec) * 1e-6; };
  return sec(r.ru_utime) + sec(r.ru_stime);
}

void install_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sa.sa_handler = on_reset_signal;
  sigaction(SIGUSR1, &sa, nullptr);
}

bool stop_requested() { return g_stop.load(std::memory_order_relaxed); }
std::uint64_t reset_requests() { return g_resets.load(std::memory_order_relaxed); }

void write_file(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) throw std::runtime_error("cannot write " + tmp);
    out << text;
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw std::runtime_error("cannot rename " + tmp + " to " + path);
}

}  // namespace segway::service
