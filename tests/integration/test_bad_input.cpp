// Bad input: each service refuses a bad config (exit 2, message naming the key), and the
// plant rejects and counts bad commands on the wire without applying them.
#include <gtest/gtest.h>

#include <filesystem>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>

#include "dds_peer.h"
#include "domains.h"
#include "loop_fixture.h"
#include "segway.h"

using segway::test::Process;
using segway::test::read_file;
namespace fs = std::filesystem;

namespace {
const std::vector<std::string> kServices = {SEGWAY_PLANT_BIN, SEGWAY_CONTROLLER_BIN, SEGWAY_SUPERVISOR_BIN};
const char* const kConfig = SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml";

fs::path work_dir(const std::string& name) {
  const fs::path d = fs::path(SEGWAY_TEST_OUT) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string write_config(const fs::path& dir, const std::string& yaml) {
  const std::string p = (dir / "bad.yaml").string();
  std::ofstream(p) << yaml;
  return p;
}

void expect_refused(const fs::path& dir, const std::vector<std::string>& args, const std::string& key) {
  for (const auto& bin : kServices) {
    const std::string log = (dir / (fs::path(bin).filename().string() + ".log")).string();
    std::vector<std::string> argv{bin};
    argv.insert(argv.end(), args.begin(), args.end());
    Process p(argv, log);
    EXPECT_EQ(p.wait(20), 2) << bin << " should refuse: " << read_file(log);
    const std::string out = read_file(log);
    EXPECT_NE(out.find(key), std::string::npos) << bin << " output does not name " << key << ": " << out;
  }
}
}  // namespace

TEST(BadConfig, UnknownKeyIsRefusedByEveryService) {
  const auto dir = work_dir("bad_unknown_key");
  const auto cfg = write_config(dir, "plant:\n  spring: {stiffnes: 100}\n");
  expect_refused(dir, {"--config", cfg}, "plant.spring.stiffnes");
}

TEST(BadConfig, ImpossibleValueIsRefusedByEveryService) {
  const auto dir = work_dir("bad_value");
  const auto cfg = write_config(dir, "plant:\n  link2: {mass: -50}\n");
  expect_refused(dir, {"--config", cfg}, "plant.link2.mass");
}

TEST(BadConfig, ImpossibleOverrideIsRefusedByEveryService) {
  const auto dir = work_dir("bad_override");
  expect_refused(dir, {"--config", kConfig, "--set", "plant.motor.u0=0"}, "plant.motor.u0");
}

TEST(BadConfig, OverrideIntoAScalarIsRefused) {
  const auto dir = work_dir("bad_override_path");
  expect_refused(dir, {"--config", kConfig, "--set", "plant.gravity.x=1"}, "plant.gravity");
}

TEST(BadConfig, UnknownQosProfileOrFileIsRefused) {
  const auto dir = work_dir("bad_qos");
  expect_refused(dir, {"--config", kConfig, "--qos-profile", "nope"}, "nope");
  expect_refused(dir, {"--config", kConfig, "--qos-file", (dir / "none.xml").string()}, "dds.qos_file");
}

TEST(BadConfig, BadHostAddressesAreRefused) {
  const auto dir = work_dir("bad_address");
  expect_refused(dir, {"--config", kConfig, "--qos-profile", "udp", "--address", "10.77.0.300", "--peer", "10.77.0.1"},
                 "dds.address: must be an IPv4 address");
  expect_refused(dir, {"--config", kConfig, "--qos-profile", "udp", "--address", "10.77.0.1"}, "dds.peers: not empty");
  expect_refused(dir, {"--config", kConfig, "--qos-profile", "udp", "--peer", "plant.local"},
                 "dds.peers[0]: must be an IPv4 address");
}

TEST(BadConfig, UnwritableOutputIsRefused) {
  const auto dir = work_dir("bad_output");
  expect_refused(dir, {"--config", kConfig, "--events", (dir / "no" / "such" / "dir" / "e.jsonl").string()},
                 "--events");
}

TEST(BadConfig, MissingFileAndBadArgumentsExitTwo) {
  const auto dir = work_dir("bad_args");
  expect_refused(dir, {"--config", (dir / "nope.yaml").string()}, "nope.yaml");
  expect_refused(dir, {"--no-such-option"}, "no-such-option");
}

TEST(BadConfig, HelpExitsZero) {
  const auto dir = work_dir("help");
  for (const auto& bin : kServices) {
    Process p({bin, "--help"}, (dir / "help.log").string());
    EXPECT_EQ(p.wait(10), 0) << bin;
    const std::string help = read_file((dir / "help.log").string());
    // The config's search order is said once (service::config_search_help).
    for (const char* says : {"--qos-profile", "$SEGWAY_CONFIG", "/etc/segway/segway.yaml", "Exit codes"})
      EXPECT_NE(help.find(says), std::string::npos) << bin << " does not say " << says << ": " << help;
  }
}

// ---------------------------------------------------------------------------- no data seen
// A run that measured nothing says so (outcome, reason, exit code) and claims nothing: what
// the loop would have measured is null, never a 0 or a false that reads as a good run.

namespace {
/// Waits (up to 30 s: a sanitizer build starts slowly) until the log holds text: the process
/// is then past its start-up and handles SIGINT.
bool wait_for_log(const fs::path& log, const std::string& text) { return segway::test::wait_for_text(log.string(), text, 30); }
}  // namespace

TEST(NoData, APlantWithNoControllerSaysNoPeerAndClaimsNothing) {
  const auto dir = work_dir("no_peer_plant");
  const std::string summary = (dir / "plant.json").string();
  Process plant({SEGWAY_PLANT_BIN, "--config", kConfig, "--domain", std::to_string(domains::kNoPlantPeer),
                 "--duration", "5", "--match-timeout-ms", "800", "--summary", summary},
                (dir / "plant.log").string());
  ASSERT_EQ(plant.wait(30), 1) << read_file((dir / "plant.log").string());
  const auto j = nlohmann::json::parse(read_file(summary));
  EXPECT_EQ(j["process"], "plant");
  EXPECT_EQ(j["outcome"], "no_peer") << j.dump(2);
  EXPECT_NE(j["reason"].get<std::string>().find("no controller matched within 800 ms"), std::string::npos) << j["reason"];
  EXPECT_EQ(j["exit_code"], 1);
  EXPECT_FALSE(j["stabilized"].get<bool>()) << "a loop that never ran kept nothing up";
  EXPECT_FALSE(j["loop_ran"].get<bool>());
  EXPECT_EQ(j["states_published"], 0);
  for (const char* unmeasured : {"fell", "final_state", "max_abs_phi1_deg", "max_abs_phi2_deg", "stale_periods",
                                 "saturated_periods", "loop_overruns", "late_commands_applied"})
    EXPECT_TRUE(j[unmeasured].is_null()) << unmeasured << " = " << j[unmeasured];
  EXPECT_EQ(j["rtt_us"]["count"], 0);
  EXPECT_TRUE(j["rtt_us"]["p50"].is_null());

  // The run's summary (tools/dev/summarize.py, as demo.sh and launch.sh use it) says the same.
  Process summarize({"/usr/bin/python3", SEGWAY_SOURCE_DIR "/tools/dev/summarize.py", dir.string()},
                    (dir / "summarize.log").string());
  EXPECT_EQ(summarize.wait(30), 1) << "nothing to summarize is a failure: " << read_file((dir / "summarize.log").string());
  EXPECT_NE(read_file((dir / "summarize.log").string()).find("outcome: no_peer"), std::string::npos)
      << read_file((dir / "summarize.log").string());
  const auto run = nlohmann::json::parse(read_file((dir / "summary.json").string()));
  EXPECT_EQ(run["outcome"], "no_peer");
  EXPECT_FALSE(run["stabilized"].get<bool>());
  EXPECT_FALSE(run.contains("rtt_us")) << "no figure of a loop that did not run: " << run.dump(2);
}

TEST(NoData, ARefusedConfigLeavesASummarySayingSoNotAnOldOne) {
  const auto dir = work_dir("refused_summary");
  for (const auto& bin : kServices) {
    const std::string summary = (dir / (fs::path(bin).filename().string() + ".json")).string();
    std::ofstream(summary) << R"({"outcome": "stabilized", "stabilized": true})" << "\n";  // an earlier run's
    Process p({bin, "--config", kConfig, "--set", "plant.motor.u0=0", "--summary", summary},
              (dir / "refused.log").string());
    ASSERT_EQ(p.wait(20), 2) << bin;
    const auto j = nlohmann::json::parse(read_file(summary));
    EXPECT_EQ(j["outcome"], "config_error") << bin << ": " << j.dump(2);
    EXPECT_NE(j["reason"].get<std::string>().find("plant.motor.u0"), std::string::npos) << j["reason"];
    EXPECT_FALSE(j.contains("stabilized")) << bin;
  }
}

TEST(NoData, APlantStoppedBeforeItsLoopStartedSaysStopped) {
  const auto dir = work_dir("stopped_plant");
  const std::string summary = (dir / "plant.json").string();
  Process plant({SEGWAY_PLANT_BIN, "--config", kConfig, "--domain", std::to_string(domains::kNoPlantPeer), "--duration", "5",
                 "--summary", summary},
                (dir / "plant.log").string());
  ASSERT_TRUE(wait_for_log(dir / "plant.log", "waiting for")) << read_file((dir / "plant.log").string());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_EQ(plant.stop(), 0) << "SIGINT is a clean stop: " << read_file((dir / "plant.log").string());
  const auto j = nlohmann::json::parse(read_file(summary));
  EXPECT_EQ(j["outcome"], "stopped") << j.dump(2);
  EXPECT_NE(j["reason"].get<std::string>().find("never started"), std::string::npos) << j["reason"];
  EXPECT_FALSE(j["stabilized"].get<bool>());
  EXPECT_TRUE(j["final_state"].is_null());
}

TEST(NoData, AControllerAndASupervisorThatSawNoPlantSayNoPeer) {
  const auto dir = work_dir("no_peer_services");
  Process controller({SEGWAY_CONTROLLER_BIN, "--config", kConfig, "--domain", std::to_string(domains::kNoDataPeers), "--summary",
                      (dir / "controller.json").string()},
                     (dir / "controller.log").string());
  Process supervisor({SEGWAY_SUPERVISOR_BIN, "--config", kConfig, "--domain", std::to_string(domains::kNoDataPeers), "--summary",
                      (dir / "supervisor.json").string()},
                     (dir / "supervisor.log").string());
  ASSERT_TRUE(wait_for_log(dir / "controller.log", "running on domain")) << read_file((dir / "controller.log").string());
  ASSERT_TRUE(wait_for_log(dir / "supervisor.log", "controllability strip")) << read_file((dir / "supervisor.log").string());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(controller.stop(), 0) << read_file((dir / "controller.log").string());
  EXPECT_EQ(supervisor.stop(), 0) << read_file((dir / "supervisor.log").string());
  const auto c = nlohmann::json::parse(read_file((dir / "controller.json").string()));
  const auto s = nlohmann::json::parse(read_file((dir / "supervisor.json").string()));
  EXPECT_EQ(c["outcome"], "no_peer") << c.dump(2);
  EXPECT_EQ(c["states_received"], 0);
  EXPECT_EQ(s["outcome"], "no_peer") << s.dump(2);
  EXPECT_EQ(s["states_seen"], 0);
  EXPECT_TRUE(s["max_margin"].is_null()) << "no state, no margin: " << s["max_margin"];
  for (const auto* j : {&c, &s})
    for (const char* common : {"process", "outcome", "reason", "exit_code", "config_digest", "cpu_seconds"})
      EXPECT_TRUE(j->contains(common)) << common << " missing in " << j->dump(2);
}

TEST(BadCommands, PlantRejectsAndCountsThemAndAppliesNothing) {
  const auto dir = work_dir("bad_commands");
  const int domain = domains::kBadCommands;
  const std::string summary = (dir / "plant.json").string();
  Process plant({SEGWAY_PLANT_BIN, "--config", kConfig, "--domain", std::to_string(domain),
                 "--no-wait", "--duration", "2", "--summary", summary, "--events", (dir / "plant.jsonl").string(),
                 "--telemetry", (dir / "telemetry.csv").string()},
                (dir / "plant.log").string());
  // A rogue controller: NaN, absurd voltages and answers to states that never existed.
  {
    namespace sd = segway::dds;
    namespace msg = segway::msg;
    segway::test::Peer rogue(domain, "default", "rogue", sd::kCommandTopic);
    auto* writer = rogue.writer(3000000);  // the plant requests 3 ms
    msg::VoltageCommand c;
    c.controller_id(1);  // it claims the configured controller's id
    const auto until = segway::test::monotonic_ns() + 1500000000LL;
    int i = 0;
    while (segway::test::monotonic_ns() < until) {
      switch (i++ % 3) {
        case 0: c.voltage(std::numeric_limits<double>::quiet_NaN()); c.state_seq(1); c.state_stamp_ns(1); break;
        case 1: c.voltage(1e6); c.state_seq(1); c.state_stamp_ns(1); break;
        case 2: c.voltage(10.0); c.state_seq(999999999); c.state_stamp_ns(12345); break;
      }
      writer->write(&c);
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  // Nothing was applied: the segway, started tilted, fell, and the run says so.
  ASSERT_EQ(plant.wait(30), 4) << read_file((dir / "plant.log").string());
  const auto j = nlohmann::json::parse(read_file(summary));
  EXPECT_EQ(j["outcome"], "fell") << j.dump(2);
  EXPECT_FALSE(j["stabilized"].get<bool>());
  for (const char* kind : {"non_finite", "out_of_range", "unknown_state"})
    EXPECT_GT(j["commands_rejected"][kind].get<int>(), 10) << kind;
  EXPECT_EQ(j["commands_applied"].get<int>(), 0) << "nothing valid was sent";
  // Nothing was applied: every period ran at 0 V.
  const auto rows = segway::test::read_csv((dir / "telemetry.csv").string());
  for (std::size_t k = 0; k < rows.size(); ++k) EXPECT_EQ(rows[k][7], 0.0) << "u in row " << k;
  EXPECT_GT(rows.size(), 1000u);
  EXPECT_NE(read_file((dir / "plant.jsonl").string()).find("\"command_rejected\""), std::string::npos);
}

namespace {
/// Keeps the newest PlantState it hears (test side; a mutex is fine here).
class LatestState : public segway::dds::CountingReaderListener {
 public:
  LatestState() : CountingReaderListener(segway::dds::kStateTopic, nullptr) {}
  void on_data_available(segway::dds::fdds::DataReader* reader) override {
    segway::msg::PlantState s;
    segway::dds::fdds::SampleInfo info;
    while (reader->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      const std::lock_guard<std::mutex> lock(mutex_);
      latest_ = s;
      ++count_;
    }
  }
  bool get(segway::msg::PlantState& out, std::uint64_t& count) {
    const std::lock_guard<std::mutex> lock(mutex_);
    out = latest_;
    count = count_;
    return count_ > 0;
  }

 private:
  std::mutex mutex_;
  segway::msg::PlantState latest_{};
  std::uint64_t count_ = 0;
};
}  // namespace

TEST(BadCommands, StaleAndOutOfOrderAnswersAreRejectedAndCounted) {
  const auto dir = work_dir("stale_commands");
  const int domain = domains::kStaleCommands;
  const std::string summary = (dir / "plant.json").string();
  Process plant({SEGWAY_PLANT_BIN, "--config", kConfig, "--domain", std::to_string(domain), "--no-wait", "--duration", "3",
                 "--summary", summary},
                (dir / "plant.log").string());
  {
    namespace sd = segway::dds;
    namespace msg = segway::msg;
    LatestState states;  // first: outlives the participant
    segway::test::Peer rogue(domain, "default", "rogue", sd::kCommandTopic);
    rogue.reader(sd::kStateTopic, &states);
    auto* writer = rogue.writer(3000000);
    const auto until = segway::test::monotonic_ns() + 2000000000LL;
    msg::PlantState s, later;
    std::uint64_t n = 0, m = 0;
    int rounds = 0;
    auto next_state = [&] {  // waits for a state newer than the n-th, into `later`
      do {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
        states.get(later, m);
      } while (m == n);
    };
    while (segway::test::monotonic_ns() < until) {
      if (!states.get(s, n)) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        continue;
      }
      // Stale: a real state, answered 6 ms after it was published.
      std::this_thread::sleep_for(std::chrono::milliseconds(6));
      msg::VoltageCommand c;
      c.controller_id(1);
      c.voltage(1.0);
      c.state_seq(s.seq());
      c.state_stamp_ns(s.stamp_ns());
      writer->write(&c);
      // Out of order: answer the newest state, then the one before it, both fresh.
      next_state();
      states.get(s, n);
      next_state();
      c.state_seq(later.seq());
      c.state_stamp_ns(later.stamp_ns());
      writer->write(&c);
      c.state_seq(s.seq());
      c.state_stamp_ns(s.stamp_ns());
      writer->write(&c);
      ++rounds;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_GT(rounds, 20);
  }
  // A volt now and then does not hold the tilted segway: it fell, and the run says so.
  ASSERT_EQ(plant.wait(30), 4) << read_file((dir / "plant.log").string());
  const auto j = nlohmann::json::parse(read_file(summary));
  EXPECT_EQ(j["outcome"], "fell") << j.dump(2);
  std::cout << "rejected: " << j["commands_rejected"].dump() << ", accepted " << j["commands_applied"] << "\n";
  EXPECT_GT(j["commands_rejected"]["stale"].get<int>(), 10);
  EXPECT_GT(j["commands_rejected"]["out_of_order"].get<int>(), 5);
  EXPECT_GT(j["commands_applied"].get<int>(), 5) << "the fresh, in-order answers were accepted";
}

// ---------------------------------------------------------------------------- segway-drive
TEST(BadDrive, EveryRefusedSetpointArgumentIsNamedAndExitsTwo) {
  const auto dir = work_dir("bad_drive");
  struct Case {
    std::vector<std::string> args;
    std::string named;
  };
  const std::vector<Case> cases = {
      {{}, "exactly one of --speed, --profile, --position"},
      {{"--profile", "0:0,2:x"}, "'2:x' is not t:v"},
      {{"--profile", "1:0,2:1"}, "the first point must be at t = 0"},
      {{"--profile", "0:0,2:1,2:0"}, "times must ascend"},
      {{"--speed", "1", "--position", "2"}, "excludes"},
      {{"--speed", "1", "--period-ms", "300"}, "is not below controller.drive.setpoint_timeout_ms"},
      {{"--speed", "1", "--set", "controller.drive.max_accel=0"}, "controller.drive.max_accel"},
  };
  int i = 0;
  for (const auto& c : cases) {
    const std::string log = (dir / ("drive" + std::to_string(i++) + ".log")).string();
    const std::string summary = (dir / "drive.json").string();
    fs::remove(summary);
    std::vector<std::string> argv{SEGWAY_DRIVE_BIN, "--config", kConfig, "--domain", std::to_string(domains::kBadDrive), "--summary", summary};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    Process p(argv, log);
    EXPECT_EQ(p.wait(20), 2) << read_file(log);
    EXPECT_NE(read_file(log).find(c.named), std::string::npos) << "does not name '" << c.named << "': " << read_file(log);
  }
  Process help({SEGWAY_DRIVE_BIN, "--help"}, (dir / "help.log").string());
  EXPECT_EQ(help.wait(10), 0);
  const std::string h = read_file((dir / "help.log").string());
  EXPECT_NE(h.find("--profile"), std::string::npos);
  EXPECT_NE(h.find("operator"), std::string::npos) << "says who may drive";
  EXPECT_NE(h.find("Exit codes"), std::string::npos);
}
