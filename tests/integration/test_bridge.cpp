// segway-bridge with the real loop and real clients the project did not write: Foxglove's own
// WebSocket client and CDR decoder (Node), @mcap/core's reader, and hostile clients.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <filesystem>
#include <map>
#include <thread>

#include <sys/resource.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "clients.h"
#include "loop_fixture.h"
#include "mcap/mcap.h"
#include "recorder.h"
#include "timed.h"

namespace segway::test {
namespace {

struct BridgeRun {
  Loop loop;
  int port;
  std::unique_ptr<Process> bridge;
  BridgeRun(const std::string& name, int domain, int port_) : loop(name, domain), port(port_) {}

  void start_bridge(std::vector<std::string> extra = {}) {
    extra.insert(extra.begin(), {"--port", std::to_string(port)});
    bridge = std::make_unique<Process>(loop.bridge_args(extra), loop.path("bridge.log"));
  }
  /// Waits until the bridge serves (its "serving" event), up to 10 s.
  bool wait_serving() const { return wait_for_text(loop.path("bridge.jsonl"), "\"serving\""); }
  std::string url() const { return "ws://127.0.0.1:" + std::to_string(port); }
  /// The bridge (serving), then the loop for `duration` s of plant time, running.
  void start_all(const std::string& duration, std::vector<std::string> bridge_extra = {}) {
    start_bridge(std::move(bridge_extra));
    ASSERT_TRUE(wait_serving()) << loop.log("bridge");
    ASSERT_TRUE(loop.start_running(duration)) << loop.log("plant");
  }
  /// Waits for the plant's end, then stops the others.
  void finish() {
    EXPECT_EQ(loop.plant->wait(30), 0) << loop.log("plant");
    loop.controller->stop();
    loop.supervisor->stop();
    EXPECT_EQ(bridge->stop(), 0) << loop.log("bridge");
  }
};

/// Telemetry rows by plant time: the plant writes every period at full precision.
std::map<double, std::vector<double>> telemetry_by_time(const std::string& path) {
  std::map<double, std::vector<double>> rows;
  for (auto& r : read_csv(path)) rows.emplace(r[0], r);
  return rows;
}

}  // namespace

TEST(Bridge, FoxgloveClientsOfEitherSubprotocolDecodeThePlantsOwnStatesAndTheRecordingHoldsEveryOne) {
  require_clients();
  BridgeRun run("bridge_clients", domains::kBridgeClients, 18000 + domains::kBridgeClients);
  ASSERT_NO_FATAL_FAILURE(run.start_all("6", {"--record", run.loop.path("run.mcap")}));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  Process v1(node("foxglove_client.mjs", {"--url", run.url(), "--subprotocol", "foxglove.websocket.v1", "--seconds",
                                          "3", "--out", run.loop.path("v1.json"), "--expect-topic", "segway/state",
                                          "--expect-topic", "segway/command", "--expect-topic", "segway/safety"}),
             run.loop.path("v1.log"));
  Process sdk(node("foxglove_client.mjs", {"--url", run.url(), "--subprotocol", "foxglove.sdk.v1", "--seconds", "3",
                                           "--out", run.loop.path("sdk.json"), "--expect-topic", "segway/state",
                                           "--unsubscribe-after", "1.5"}),
              run.loop.path("sdk.log"));
  EXPECT_EQ(v1.wait(30), 0) << read_file(run.loop.path("v1.log"));
  EXPECT_EQ(sdk.wait(30), 0) << read_file(run.loop.path("sdk.log"));
  run.finish();

  // What the clients decoded is what the plant integrated, bit for bit, for the same plant time.
  const auto rows = telemetry_by_time(run.loop.path("telemetry.csv"));
  for (const char* who : {"v1.json", "sdk.json"}) {
    const auto j = nlohmann::json::parse(read_file(run.loop.path(who)));
    const auto& states = j["state"];
    ASSERT_GT(states.size(), 100u) << who << ": the client decoded too few states";
    std::size_t matched = 0;
    for (const auto& s : states) {
      const auto it = rows.find(s["sim_time"].get<double>());
      if (it == rows.end()) continue;
      ++matched;
      for (int i = 0; i < 3; ++i) {
        ASSERT_EQ(s["phi"][i].get<double>(), it->second[1 + i]) << who << " seq " << s["seq"];
        ASSERT_EQ(s["omega"][i].get<double>(), it->second[4 + i]) << who << " seq " << s["seq"];
      }
    }
    // Every state the plant published is a telemetry row, but the first one (seq 0, before the loop).
    EXPECT_GE(matched + 1, states.size()) << who;
    EXPECT_FALSE(j["command"].empty()) << who;
    EXPECT_FALSE(j["safety"].empty()) << who;
    EXPECT_EQ(j["metadata"]["naming"], "segway");
  }

  // The bridge's own account: every state of the plant's run, from the first it held to the
  // last, and every one in the recording.
  const auto b = run.loop.summary("bridge");
  EXPECT_EQ(b["outcome"], "served");
  ASSERT_EQ(b["plant_runs"].size(), 1u);
  const auto& pr = b["plant_runs"][0];
  const std::uint64_t published = run.loop.summary("plant")["states_published"].get<std::uint64_t>();
  if (kTimed) {
    EXPECT_EQ(pr["missing"], 0) << pr;
    EXPECT_GE(pr["states"].get<std::uint64_t>() + 300, published) << "the bridge joined late or lost states";
  }
  EXPECT_GE(b["live"]["clients"].get<int>(), 2);
  // The sdk client unsubscribed from the command, safety and setpoint channels after 1.5 s: the
  // bridge counted the three, and nothing came on them afterwards (the client checks that, and
  // that the states went on).
  EXPECT_EQ(b["live"]["unsubscriptions"].get<int>(), 3) << b["live"];
  const auto sdk_out = nlohmann::json::parse(read_file(run.loop.path("sdk.json")));
  ASSERT_EQ(sdk_out["unsubscribed"].size(), 3u) << sdk_out["unsubscribed"];
  for (const auto& u : sdk_out["unsubscribed"]) EXPECT_EQ(u["late"], 0) << u;
  EXPECT_GT(sdk_out["states_after_unsubscribe"].get<int>(), kTimed ? 100 : 0);
  EXPECT_EQ(b["record"]["dropped"], 0);
  EXPECT_EQ(b["record"]["error"], "");
  Process check(node("mcap_check.mjs", {run.loop.path("run.mcap"), "--expect-topic",
                                         "segway/state:" + std::to_string(pr["states"].get<std::uint64_t>())}),
                run.loop.path("mcap_check.log"));
  EXPECT_EQ(check.wait(60), 0) << read_file(run.loop.path("mcap_check.log"));
}

TEST(Bridge, TheLivePageInARealBrowserShowsThePlantsStateAndTheDrawingMoves) {
  require_clients();
  BridgeRun run("bridge_browser", domains::kBridgeBrowser, 18000 + domains::kBridgeBrowser);
  // The loop runs until the browser is done, so that a browser that starts slowly (a loaded
  // machine, a sanitizer build) still sees it, and it drives at 0.5 m/s, so that there is
  // motion to draw whenever the page looks (a segway at rest draws the same pixels).
  ASSERT_NO_FATAL_FAILURE(run.start_all("0"));
  Process drive(run.loop.args(SEGWAY_DRIVE_BIN, "drive", {"--speed", "0.5"}), run.loop.path("drive.log"));
  const std::string shot = run.loop.path("live_view.png");
  const int rc = run_browser({}, "http://127.0.0.1:" + std::to_string(run.port) + "/", run.loop.path("browser.json"),
                             shot, run.loop.path("browser.log"));
  ASSERT_EQ(rc, 0) << read_file(run.loop.path("browser.log"));
  drive.stop();
  EXPECT_EQ(run.loop.plant->stop(), 0) << run.loop.log("plant");
  run.finish();
  EXPECT_TRUE(fs::exists(shot) && fs::file_size(shot) > 10000) << "no screenshot";

  // The φ1 the page shows is the plant's φ1 of the state it drew (to its two decimals).
  const auto rows = telemetry_by_time(run.loop.path("telemetry.csv"));
  const auto j = nlohmann::json::parse(read_file(run.loop.path("browser.json")));
  std::size_t matched = 0;
  for (const auto& s : j["samples"]) {
    const auto it = rows.find(s["sim_time"].get<double>());
    if (it == rows.end()) continue;
    ++matched;
    EXPECT_NEAR(s["shown_phi1_deg"].get<double>(), it->second[2] * 180 / M_PI, 0.0051) << "at t = " << s["sim_time"];
  }
  EXPECT_GE(matched, 5u) << "too few of the page's samples are states of the plant's telemetry";
  EXPECT_GE(run.loop.summary("bridge")["live"]["pages_served"].get<int>(), 1);
}

namespace {
long rss_kb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}
}  // namespace

TEST(Bridge, HostileClientsAreRefusedAndCountedWhileTheOthersAreServedAndTheLoopHolds) {
  require_clients();
  BridgeRun run("bridge_hostile", domains::kBridgeHostile, 18000 + domains::kBridgeHostile);
  ASSERT_NO_FATAL_FAILURE(run.start_all("12"));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const long rss_before = rss_kb(run.bridge->pid());
  Process hostile(node("hostile.mjs", {"--url", run.url(), "--storm", "300", "--out", run.loop.path("hostile.json")}),
                  run.loop.path("hostile.log"));
  EXPECT_EQ(hostile.wait(90), 0) << read_file(run.loop.path("hostile.log"));
  const long rss_after = rss_kb(run.bridge->pid());
  run.finish();

  const auto b = run.loop.summary("bridge");
  const auto& live = b["live"];
  for (const auto& [kind, n] : {std::pair{"malformed", 6}, {"unknown_op", 1}, {"unsupported_op", 2},
                                {"unknown_channel", 1}, {"binary", 1}, {"oversized", 1}})
    EXPECT_EQ(live["refused"][kind], n) << kind << ": " << live;
  EXPECT_EQ(live["http_refused"], 5) << live;
  EXPECT_GE(live["bad_requests"].get<int>(), 1) << live;
  // The storm comes 50 at a time: those over --max-clients (32) are answered 503, the rest served.
  EXPECT_GE(live["clients"].get<int>() + live["clients_refused"].get<int>(), 300) << live;
  // How soon a stalled client's socket fills depends on how fast this build serves it.
  if (kTimed)
    EXPECT_GT(live["frames_dropped"].get<std::uint64_t>(), 0u) << "the client that stopped reading lost nothing?" << live;
  // The stalled client's frames are dropped, not kept: the bridge's memory does not grow for it.
  // (Not under a sanitizer: AddressSanitizer keeps freed memory in quarantine, and both keep
  // shadow memory, so there RSS grows by design.)
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  EXPECT_LT(rss_after - rss_before, 64 * 1024) << "RSS " << rss_before << " -> " << rss_after << " kB";
#else
  std::printf("bridge RSS %ld -> %ld kB (not bounded under a sanitizer)\n", rss_before, rss_after);
#endif
  // Nothing a client sent reached the loop: the plant applied no command but the controller's.
  const auto plant = run.loop.summary("plant");
  EXPECT_EQ(plant["outcome"], "stabilized") << plant;
  for (const char* kind : {"non_finite", "out_of_range", "unknown_controller", "config_mismatch", "unknown_state"})
    EXPECT_EQ(plant["commands_rejected"][kind], 0) << kind << ": " << plant["commands_rejected"];
}

TEST(Replay, ARecordedRunReplayedIntoTheSameLawIsAnsweredBitForBitAndAnotherLawsDifferencesAreShown) {
  BridgeRun run("replay", domains::kReplay, 18000 + domains::kReplay);
  run.start_bridge({"--no-live", "--record", run.loop.path("run.mcap")});
  ASSERT_TRUE(read_file(run.loop.path("bridge.log")).find("config error") == std::string::npos);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ASSERT_TRUE(run.loop.start_running("2")) << run.loop.log("plant");
  run.finish();

  // The same law, a controller started afresh: every state answered, and with the very voltage
  // recorded (the law is a function of the state).
  const auto replay = [&](const std::string& name, std::vector<std::string> controller_sets) {
    std::vector<std::string> ctl = run.loop.args(SEGWAY_CONTROLLER_BIN, "controller-" + name, {"--controller-id", "1"});
    for (const auto& s : controller_sets) ctl.insert(ctl.end(), {"--set", s});
    Process controller(ctl, run.loop.path("controller-" + name + ".log"));
    std::vector<std::string> a{SEGWAY_REPLAY_BIN};
    a.insert(a.end(), run.loop.common.begin(), run.loop.common.end());
    a.insert(a.end(), {run.loop.path("run.mcap"), "--speed", "max", "--compare", run.loop.path(name + ".csv"),
                       "--summary", run.loop.path("replay-" + name + ".json")});
    Process r(a, run.loop.path("replay-" + name + ".log"));
    EXPECT_EQ(r.wait(60), 0) << read_file(run.loop.path("replay-" + name + ".log"));
    controller.stop();
    return run.loop.summary("replay-" + name);
  };
  const auto same = replay("same", {});
  EXPECT_EQ(same["outcome"], "served") << same;
  EXPECT_EQ(same["states_answered"], same["states_in_run"]) << same;
  // Every state the recorded controller answered is compared (the first state goes out before
  // the loop runs, and the last one's answer may come after the plant stopped).
  EXPECT_EQ(same["compared"], same["recorded_answers"]) << same;
  if (kTimed) EXPECT_GE(same["recorded_answers"].get<int>() + 3, same["states_in_run"].get<int>()) << same;
  EXPECT_EQ(same["max_abs_difference_v"], 0.0) << same;
  const auto other = replay("lqr", {"controller.law=lqr"});
  EXPECT_EQ(other["states_answered"], other["states_in_run"]) << other;
  EXPECT_GT(other["max_abs_difference_v"].get<double>(), 0.1) << "another law answered the recorded states the same?";
  const auto rows = read_csv(run.loop.path("lqr.csv"));
  EXPECT_EQ(rows.size(), other["states_in_run"].get<std::size_t>());

  // The analysis reads the recording too: the model's prediction from its first state, beside it.
  {
    Process a({SEGWAY_ANALYSIS_BIN, "transient", "--config", SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml", "--from",
               run.loop.path("run.mcap"), "--csv", run.loop.path("transient.csv")},
              run.loop.path("transient.log"));
    EXPECT_EQ(a.wait(60), 0) << read_file(run.loop.path("transient.log"));
    const auto rows = read_csv(run.loop.path("transient.csv"));
    ASSERT_GT(rows.size(), 1000u);
    ASSERT_EQ(rows[0].size(), 12u) << "no recorded columns beside the model's";
    double worst = 0;
    for (const auto& r : rows)
      if (std::isfinite(r[9])) worst = std::max(worst, std::abs(r[2] - r[9]));
    // The same model, sampled the same way: what differs is the loop's own round trip.
    // (Under a sanitizer the loop's round trip is several times longer, and the model differs more.)
    if (kTimed) EXPECT_LT(worst, 1.0) << "the model's phi1 and the recorded one differ by " << worst << " deg";
  }

  // identify reads the recording as it reads the telemetry: the same run, the same fit.
  {
    const auto identify = [&](const std::string& from, const std::string& out) {
      Process a({SEGWAY_ANALYSIS_BIN, "identify", "--config", SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml", "--run",
                 from, "--min-seconds", "1", "--no-refine", "--json", run.loop.path(out)},
                run.loop.path(out + ".log"));
      EXPECT_EQ(a.wait(60), 0) << read_file(run.loop.path(out + ".log"));
      return nlohmann::json::parse(read_file(run.loop.path(out)));
    };
    const nlohmann::json m = identify(run.loop.path("run.mcap"), "identify-mcap.json");
    const nlohmann::json t = identify(run.loop.path("telemetry.csv"), "identify-csv.json");
    // The same run: the recording (best effort, like the loop's state topic) may miss a state at
    // its start or end on a loaded machine; one missing inside would be refused as a gap in seq.
    EXPECT_NEAR(m["samples"].get<double>(), t["samples"].get<double>(), 3) << "the recording is the telemetry's run";
    for (std::size_t i = 0; i < t["linear"].size(); ++i) {
      const double a = m["linear"][i]["value"].get<double>(), b = t["linear"][i]["value"].get<double>();
      EXPECT_NEAR(a, b, 1e-3 * std::abs(b)) << t["linear"][i]["name"];  // the round trip: ns there, 0.1 us here
    }
    EXPECT_NEAR(t["linear"][0]["value"].get<double>(), 50.0, 2.5) << "m2 of the Fig. 4 run, 2 s, stage 1 alone";
  }

  // Bad recordings are refused naming the file and the fault, exit 2.
  const auto refused = [&](const std::string& file, std::vector<std::string> extra, const std::string& says) {
    std::vector<std::string> a{SEGWAY_REPLAY_BIN};
    a.insert(a.end(), run.loop.common.begin(), run.loop.common.end());
    a.push_back(file);
    a.insert(a.end(), extra.begin(), extra.end());
    Process r(a, run.loop.path("refused.log"));
    EXPECT_EQ(r.wait(30), 2) << file;
    const std::string log = read_file(run.loop.path("refused.log"));
    EXPECT_NE(log.find(says), std::string::npos) << log;
    EXPECT_NE(log.find(file), std::string::npos) << log;
  };
  const std::string whole = read_file(run.loop.path("run.mcap"));
  std::ofstream(run.loop.path("cut.mcap"), std::ios::binary) << whole.substr(0, whole.size() / 2);
  refused(run.loop.path("cut.mcap"), {}, "truncated");
  std::string flipped = whole;
  flipped[flipped.size() / 3] = static_cast<char>(flipped[flipped.size() / 3] ^ 0x5a);
  std::ofstream(run.loop.path("flipped.mcap"), std::ios::binary) << flipped;
  refused(run.loop.path("flipped.mcap"), {}, "chunk");
  std::ofstream(run.loop.path("not.mcap")) << "t,phi0\n0,0\n";
  refused(run.loop.path("not.mcap"), {}, "magic");
  refused(run.loop.path("run.mcap"), {"--epoch", "1234"}, "no plant run of epoch 0000000000001234");
}

// The recorder's queue in the bridge process, on its own: a writer held off (a CPU hog, a flood)
// leaves a backlog, and the buffers the DDS thread fills and the writer empties grew to the
// largest one seen: the soak's hour showed the bridge's RSS rising in steps (+544 KB at minute
// 7, +188 KB at minute 30, all anonymous), 3.5 % in all. Now both are made resident at their
// working size (2 MiB) when the recorder starts; a backlog within it touches no new page.
TEST(Recorder, ABacklogWithinItsWorkingSizeTouchesNoNewPage) {
  const std::string path = std::string(SEGWAY_TEST_OUT) + "/recorder_backlog.mcap";
  std::filesystem::create_directories(SEGWAY_TEST_OUT);
  const std::vector<observe::ChannelInfo> channels = {{1, "segway/state", "segway::msg::PlantState", "struct PlantState { double t; };"}};
  bridge::Recorder rec(path, channels);
  std::vector<std::uint8_t> payload(100, 0x5a);
  std::uint32_t seq = 0;
  const auto feed = [&](int n) {
    for (int i = 0; i < n; ++i, ++seq) {
      payload[seq % payload.size()] = static_cast<std::uint8_t>(seq);
      rec.on_sample(1, seq, 1'000'000ull + seq * 1000ull, 1'000'000ull + seq * 1000ull, payload.data(), payload.size());
    }
  };
  const auto minor_faults = [] {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);  // the writer's thread too
    return u.ru_minflt;
  };
  const auto wait_recorded = [&] {
    for (int i = 0; i < 500 && rec.recorded() < seq; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_EQ(rec.recorded(), seq) << "the writer took every sample";
  };
  // Warm: the writer's chunk, its compression and its index, with 4 MiB of samples in 1000-sample steps.
  for (int k = 0; k < 30; ++k) {
    feed(1000);
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  ASSERT_NO_FATAL_FAILURE(wait_recorded());
  const long before = minor_faults();
  // Backlogs of ~1.5 MiB each (10 000 samples at once, faster than the writer's 20 ms batches take them).
  for (int k = 0; k < 5; ++k) {
    feed(10'000);
    ASSERT_NO_FATAL_FAILURE(wait_recorded());
  }
  const long faults = minor_faults() - before;
  RecordProperty("minor_faults", static_cast<int>(faults));
  std::cout << "minor page faults over 5 backlogs of ~1.5 MiB: " << faults << "\n";
  // 1 here, 1 477 before the buffers were made resident at the start (each backlog grew them anew).
  if (kTimed) EXPECT_LE(faults, 16) << "a backlog within the working size made new pages resident";
  rec.close();
  EXPECT_EQ(rec.dropped(), 0u);
  EXPECT_EQ(rec.error(), "");
  EXPECT_EQ(mcap::Reader(path).message_count(), seq);
  std::filesystem::remove(path);
}

}  // namespace segway::test
