#pragma once
/// @file
/// Starts the three real services on a private domain, as a user would, for one test.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <filesystem>
#include <limits>
#include <memory>
#include <thread>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "domains.h"
#include "process.h"

namespace segway::test {

namespace fs = std::filesystem;

/// The services run at SCHED_FIFO 20 where the machine permits it, as deploy/demo.sh and the
/// systemd units run them; elsewhere at normal priority.
inline const std::vector<std::string>& rt_prefix() {
  static const std::vector<std::string> prefix = [] {
    if (std::system("chrt -f 20 true >/dev/null 2>&1") == 0) return std::vector<std::string>{"/usr/bin/chrt", "-f", "20"};
    return std::vector<std::string>{};
  }();
  return prefix;
}

/// --set overrides for the plant's initial state: φ1 = phi1_deg, φ2 = 0, ω0 = 0.
inline std::vector<std::string> initial_lean(int phi1_deg) {
  return {"simulation.initial_state.phi1_deg=" + std::to_string(phi1_deg), "simulation.initial_state.phi2_deg=0",
          "simulation.initial_state.omega0=0"};
}

struct Loop {
  fs::path dir;
  int domain;
  std::vector<std::string> common;  // config and overrides for every service
  std::unique_ptr<Process> supervisor, controller, plant;
  bool normal_priority = false;  ///< every process at normal priority, as without real-time rights

  Loop(const std::string& name, int domain_id, std::vector<std::string> sets = {})
      : dir(fs::path(SEGWAY_TEST_OUT) / name), domain(domain_id) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    common = {"--config", SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml", "--domain", std::to_string(domain)};
    for (const auto& s : sets) common.insert(common.end(), {"--set", s});
  }
  std::string path(const std::string& file) const { return (dir / file).string(); }

  /// bin's argv as `who`: the real-time prefix (none for "bridge"), common, its events and summary, extra.
  std::vector<std::string> args(const std::string& bin, const std::string& who, std::vector<std::string> extra = {}) const {
    std::vector<std::string> a = normal_priority || who == "bridge" ? std::vector<std::string>{} : rt_prefix();
    // The supervisor watches the loop from outside the real-time class (nice -10, as the
    // units and launch.sh run it): reading a flood of commands costs it half a core on this
    // VM, and as a real-time task that pushed the machine into RT throttling, which stalled
    // the loop for 50-70 ms (docs/faults.md).
    if (!a.empty() && who.rfind("supervisor", 0) == 0) a = {"/usr/bin/nice", "-n", "-10"};
    a.push_back(bin);
    a.insert(a.end(), common.begin(), common.end());
    a.insert(a.end(), {"--events", path(who + ".jsonl"), "--summary", path(who + ".json")});
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }
  /// segway-bridge's argv on this loop: no real-time prefix (it runs below the loop by design, as
  /// launch.sh starts it), its events and summary beside the others'.
  std::vector<std::string> bridge_args(const std::vector<std::string>& extra) const {
    return args(SEGWAY_BRIDGE_BIN, "bridge", extra);
  }
  void start_supervisor() { supervisor = std::make_unique<Process>(args(SEGWAY_SUPERVISOR_BIN, "supervisor"), path("supervisor.log")); }
  std::unique_ptr<Process> backup;  // the hot-standby controller, id 2
  void start_controller() {
    controller = std::make_unique<Process>(args(SEGWAY_CONTROLLER_BIN, "controller", {"--controller-id", "1"}),
                                           path("controller.log"));
  }
  void start_backup() {
    backup = std::make_unique<Process>(args(SEGWAY_CONTROLLER_BIN, "controller-backup", {"--controller-id", "2"}),
                                       path("controller-backup.log"));
  }
  void start_plant(std::vector<std::string> extra) {
    extra.insert(extra.end(), {"--telemetry", path("telemetry.csv")});
    plant = std::make_unique<Process>(args(SEGWAY_PLANT_BIN, "plant", extra), path("plant.log"));
  }
  /// The three services as launch.sh starts them: supervisor, controller (and the backup), then
  /// the plant, which runs `duration` seconds of plant time once both have matched (with `plant_extra`).
  void start_loop(const std::string& duration, const std::vector<std::string>& plant_extra = {},
                  bool with_backup = false) {
    start_supervisor();
    start_controller();
    if (with_backup) start_backup();
    std::vector<std::string> extra = {"--duration", duration, "--wait-for-supervisor"};
    extra.insert(extra.end(), plant_extra.begin(), plant_extra.end());
    start_plant(extra);
  }
  /// Waits (up to 10 s) until the plant reports that its loop runs.
  bool wait_for_loop_start() const { return wait_for_text(path("plant.jsonl"), "\"loop_start\""); }
  /// start_loop, then wait_for_loop_start.
  bool start_running(const std::string& duration, const std::vector<std::string>& plant_extra = {},
                     bool with_backup = false) {
    start_loop(duration, plant_extra, with_backup);
    return wait_for_loop_start();
  }
  /// The plant's end (exit 0 within timeout_s), then stop_peers.
  void finish(double timeout_s = 60) {
    ASSERT_EQ(plant->wait(timeout_s), 0) << log("plant");
    stop_peers();
  }
  /// Stops the controller, the backup if one was started, and the supervisor: each exits 0.
  virtual void stop_peers() {
    const std::pair<Process*, const char*> peers[] = {
        {controller.get(), "controller"}, {backup.get(), "controller-backup"}, {supervisor.get(), "supervisor"}};
    for (const auto& [p, who] : peers)
      if (p) EXPECT_EQ(p->stop(), 0) << who << ": " << log(who);
  }
  nlohmann::json summary(const std::string& who) const { return nlohmann::json::parse(read_file(path(who + ".json"))); }
  std::string log(const std::string& who) const { return read_file(path(who + ".log")); }

  bool read_events_contain(const std::string& who, const std::string& event) const {
    return read_file(path(who + ".jsonl")).find("\"" + event + "\"") != std::string::npos;
  }

  /// The mono_ns of the plant's loop_start (its plant time 0), or -1.
  std::int64_t loop_start_ns() const {
    for (const auto& e : events("plant"))
      if (e["event"] == "loop_start") return e["mono_ns"].get<std::int64_t>();
    return -1;
  }

  /// The first `event` on `topic` ("": any) that `who` reported at or after t0 (monotonic ns), or null.
  nlohmann::json first_event(const std::string& who, const std::string& event, const std::string& topic = "",
                             std::int64_t t0 = std::numeric_limits<std::int64_t>::min()) const {
    for (const auto& e : events(who))
      if (e["event"] == event && (topic.empty() || e.value("topic", "") == topic) && e["mono_ns"].get<std::int64_t>() >= t0)
        return e;
    return nullptr;
  }
  /// The mono_ns of that event, or -1.
  std::int64_t first_event_ns(const std::string& who, const std::string& event, const std::string& topic = "",
                              std::int64_t t0 = std::numeric_limits<std::int64_t>::min()) const {
    const nlohmann::json e = first_event(who, event, topic, t0);
    return e.is_null() ? -1 : e["mono_ns"].get<std::int64_t>();
  }

  /// Events of one process, parsed.
  std::vector<nlohmann::json> events(const std::string& who) const {
    std::vector<nlohmann::json> out;
    std::ifstream in(path(who + ".jsonl"));
    for (std::string line; std::getline(in, line);)
      if (!line.empty()) out.push_back(nlohmann::json::parse(line));
    return out;
  }
};

/// The plant's telemetry: t, phi0..2, omega0..2, u, rtt_us (NaN: no new command), flags.
inline std::vector<std::vector<double>> read_csv(const std::string& path) {
  std::vector<std::vector<double>> rows;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<double> r;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) r.push_back(cell == "nan" ? NAN : std::stod(cell));
    rows.push_back(r);
  }
  return rows;
}

}  // namespace segway::test
