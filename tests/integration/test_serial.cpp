// The hardware path with the real processes: segway-board-sim (the CVODE model behind the
// serial protocol, on a pty), segway-plant --backend serial (the bridge), the controller and
// the supervisor, unchanged. What a user with a motor board meets: a run from the Fig. 4
// state, corrupted frames, the board gone, the bridge stalled, a board of another version.
#include <gtest/gtest.h>

#include <csignal>
#include <string>

#include "fault_support.h"
#include "identify_support.h"
#include "loop_fixture.h"
#include "model/segway_model.h"

using namespace segway::test;
using segway::kDegPerRad;
using nlohmann::json;

// Under ThreadSanitizer these four cases (three DDS services and the emulator at 1 kHz) now and
// then end a service with a report from inside Debian's uninstrumented Fast DDS 2.9.1 that the
// suppressions do not catch (exit 66): seen in 2 of 3 runs of a case, never in the ASan or
// release builds. They run there; the board/bridge code itself is TSan-tested in
// SerialBackend.* and BoardSim.* (tools/dev/sanitizers/README.md).
#if defined(__SANITIZE_THREAD__)
#define SKIP_UNDER_TSAN() GTEST_SKIP() << "Fast DDS-internal TSan reports with three services and the emulator (tools/dev/sanitizers/README.md)"
#else
#define SKIP_UNDER_TSAN() (void)0
#endif

namespace {
constexpr int kExitBackendFault = 3;

struct SerialLoop : Loop {
  std::unique_ptr<Process> board;

  SerialLoop(const std::string& name, int domain_id, std::vector<std::string> sets = {})
      : Loop(name, domain_id, with_sanitizer_slack(std::move(sets))) {}

  /// This VM delays even a SCHED_FIFO task now and then by several ms (bench/wakeup_latency:
  /// up to 6.6 ms at 1 kHz), and more under a sanitizer: these cases test what the bridge does
  /// with corrupted frames, a stall, a lost board, not how soon a silent board is noticed
  /// (SerialBackend.ASilentBoardIs... does that), so the bridge waits longer for a frame here.
  static std::vector<std::string> with_sanitizer_slack(std::vector<std::string> sets) {
    sets.push_back(kTimed ? "plant.serial.frame_timeout_periods=50" : "plant.serial.frame_timeout_periods=200");
    return sets;
  }

  std::string tty() const { return path("board.tty"); }

  /// The emulator, above the services' priority (it is the machine: launch.sh runs it so);
  /// returns once its pty exists.
  bool start_board(const std::vector<std::string>& extra = {}) {
    std::vector<std::string> a = rt_prefix();
    if (!a.empty()) a.back() = std::to_string(std::stoi(a.back()) + 2);
    a.push_back(SEGWAY_BOARD_SIM_BIN);
    for (std::size_t i = 0; i < common.size(); ++i)
      if (common[i] == "--domain") ++i;  // the board is no DDS participant: no --domain D
      else a.push_back(common[i]);
    a.insert(a.end(), {"--link", tty(), "--events", path("board-sim.jsonl"), "--summary", path("board-sim.json")});
    a.insert(a.end(), extra.begin(), extra.end());
    board = std::make_unique<Process>(a, path("board-sim.log"));
    for (int i = 0; i < 500 && !fs::exists(tty()); ++i) sleep_ms(10);
    return fs::exists(tty());
  }
  void start_bridge(std::vector<std::string> extra) {
    extra.insert(extra.end(), {"--backend", "serial", "--device", tty()});
    start_plant(extra);
  }
  int count_events(const std::string& who, const std::string& event) const {
    int n = 0;
    for (const auto& e : events(who)) n += e["event"] == event;
    return n;
  }
  /// The peers, then the board.
  void stop_peers() override {
    Loop::stop_peers();
    EXPECT_EQ(board->stop(), 0) << log("board-sim");
  }
};

void start_all(SerialLoop& loop, const std::string& duration, const std::vector<std::string>& board_args = {}) {
  ASSERT_TRUE(loop.start_board(board_args)) << loop.log("board-sim");
  loop.start_supervisor();
  loop.start_controller();
  loop.start_bridge({"--duration", duration, "--wait-for-supervisor"});
  ASSERT_TRUE(loop.wait_for_loop_start()) << loop.log("plant");
}
}  // namespace

TEST(Serial, TheFig4StateIsStabilizedThroughTheBridgeAndTheBoardEmulator) {
  SKIP_UNDER_TSAN();
  SerialLoop loop("serial_fig4", domains::kSerialFig4);  // the shipped config: the Fig. 4 state, |u| <= 24 V
  ASSERT_NO_FATAL_FAILURE(start_all(loop, "8"));
  ASSERT_NO_FATAL_FAILURE(loop.finish());
  const json s = loop.summary("plant"), b = loop.summary("board-sim");
  expect_upright(s);
  EXPECT_GT(s["max_abs_phi1_deg"].get<double>(), 12.0) << "it started from the Fig. 4 lean";
  const json& be = s["backend"];
  EXPECT_EQ(be["name"], "serial");
  EXPECT_TRUE(be["pty"].get<bool>());
  EXPECT_GE(be["frames"]["sensor"].get<long>(), s["states_published"].get<long>());
  EXPECT_EQ(be["frames"]["crc_errors"], 0);
  EXPECT_EQ(be["frames"]["framing_errors"], 0);
  // The longest interval between the board's frames, as the bridge took them: a period or more.
  const json& gaps = be["frame_gaps"];
  std::cout << "frame gaps: " << gaps.dump() << "\n";
  EXPECT_GE(gaps["max_us"].get<double>(), 900.0) << gaps.dump();
  EXPECT_GE(gaps["over_2_periods"].get<int>(), gaps["over_5_periods"].get<int>());
  // The bridge writes one command per sensor frame, so the board's watchdog (20 ms) can only
  // trip where the loop's stream itself stopped for about as long: this VM now and then
  // freezes a SCHED_FIFO process for 20 ms or more (docs/performance.md), and a sanitizer
  // slows the bridge that much. A trip with no such gap in the telemetry is a bridge that
  // did not write: that is the failure. Each stall is reported.
  const auto rows = read_csv(loop.path("telemetry.csv"));
  int stalls = 0;  // gaps in the measurement stream within 2 periods of the watchdog or longer
  for (std::size_t k = 1; k < rows.size(); ++k)
    if (rows[k][0] - rows[k - 1][0] >= 0.020 - 0.002) ++stalls;
  RecordProperty("loop_stalls_over_18ms", stalls);
  std::cout << "board watchdog trips " << b["watchdog_trips"] << ", bridge saw " << be["watchdog_trips"]
            << ", loop stalls >= 18 ms " << stalls << "\n";
  EXPECT_LE(b["watchdog_trips"].get<int>(), stalls) << "a watchdog trip without a stall: the bridge did not write";
  EXPECT_LE(be["watchdog_trips"].get<int>(), b["watchdog_trips"].get<int>());
  EXPECT_GE(b["commands_received"].get<long>(), s["states_published"].get<long>() - 2);
  EXPECT_EQ(loop.summary("supervisor")["safe_stop_reason"], "");
  if (kTimed) EXPECT_LT(s["rtt_us"]["p99"].get<double>(), 1000.0) << "state to command within a period";
}

TEST(Serial, CorruptedFramesAreCountedAndNeverUsedAndTheLoopHolds) {
  SKIP_UNDER_TSAN();
  SerialLoop loop("serial_corrupt", domains::kSerialCorrupt);
  ASSERT_NO_FATAL_FAILURE(start_all(loop, "6", {"--corrupt-rate", "0.01", "--seed", "7"}));
  ASSERT_NO_FATAL_FAILURE(loop.finish());
  const json s = loop.summary("plant"), b = loop.summary("board-sim");
  expect_upright(s);
  const long corrupted = b["frames_corrupted"].get<long>();
  const json& fr = s["backend"]["frames"];
  const long refused = fr["crc_errors"].get<long>() + fr["framing_errors"].get<long>();
  EXPECT_GT(corrupted, b["frames_sent"].get<long>() / 200) << "1% of the frames the board sent (~6000)";
  // Each corrupted frame is refused (a byte turned 0x00 splits it in two: two refusals);
  // the last one or two may still be on the line when the bridge stops.
  EXPECT_GE(refused, corrupted - 2);
  EXPECT_LE(fr["sensor"].get<long>(), b["frames_sent"].get<long>() - corrupted) << "none of them was used";
  // And no state jumped: consecutive measurements differ by what the dynamics allow in the
  // time between them, 1 degree a period. A stall of the loop under load (a sanitizer, a busy
  // machine) spans several periods, and the lean moves on.
  const auto rows = read_csv(loop.path("telemetry.csv"));
  const double period_s = s["period_us"].get<double>() * 1e-6;
  double max_step_deg = 0;  // per period
  for (std::size_t k = 1; k < rows.size(); ++k) {
    const double periods = std::max(1.0, (rows[k][0] - rows[k - 1][0]) / period_s);
    max_step_deg = std::max(max_step_deg, std::abs(rows[k][2] - rows[k - 1][2]) * kDegPerRad / periods);
  }
  EXPECT_LT(max_step_deg, 1.0);
  report({"corrupted sensor frames (1%, segway-board-sim --corrupt-rate 0.01)", s["stabilized"].get<bool>(), NAN, NAN, std::nullopt,
          {{"frames_corrupted", corrupted}, {"refused_by_bridge", refused}, {"max_step_deg", max_step_deg}}});
}

TEST(Serial, TheBoardGoneIsABackendFaultWithinTwoPeriodsAndTheSupervisorStops) {
  SKIP_UNDER_TSAN();
  SerialLoop loop("serial_board_killed", domains::kSerialBoardKilled, kNearUpright);
  // The recorder beside it: the run's account must hold the flagged last state once.
  Process bridge(loop.bridge_args({"--no-live", "--record", loop.path("run.mcap")}), loop.path("bridge.log"));
  ASSERT_TRUE(wait_for_text(loop.path("bridge.log"), "recording into")) << loop.log("bridge");
  ASSERT_NO_FATAL_FAILURE(start_all(loop, "30"));
  sleep_ms(2000);
  const std::int64_t killed_at = monotonic_ns();
  loop.board->signal(SIGKILL);
  EXPECT_EQ(loop.plant->wait(10), kExitBackendFault) << loop.log("plant");
  sleep_ms(300);  // the supervisor's status loop sees the flagged last state
  EXPECT_EQ(loop.controller->stop(), 0);
  EXPECT_EQ(loop.supervisor->stop(), 0);
  loop.board->wait(5);

  json fault;
  for (const auto& e : loop.events("plant"))
    if (e["event"] == "backend_fault") fault = e;
  ASSERT_FALSE(fault.is_null()) << "a backend_fault event in the plant's events";
  EXPECT_EQ(fault["error"], "disconnected");
  EXPECT_EQ(fault["backend"], "serial");
  const double after_ms = double(fault["mono_ns"].get<std::int64_t>() - killed_at) * 1e-6;
  if (kTimed) EXPECT_LE(after_ms, 2.0) << "within 2 periods of the board's end closing";
  const std::string log = loop.log("plant");
  EXPECT_NE(log.find("the serial backend failed: disconnected"), std::string::npos) << log;
  const json s = loop.summary("plant");
  EXPECT_EQ(s["backend_fault"]["error"], "disconnected");
  EXPECT_FALSE(s["stabilized"].get<bool>()) << "a run that lost its sensors did not end well";
  EXPECT_EQ(s["outcome"], "backend_fault") << s["reason"];
  const json sup = loop.summary("supervisor");
  EXPECT_NE(sup["safe_stop_reason"].get<std::string>().find("backend fault"), std::string::npos) << sup.dump(2);
  // The plant says its flagged last state again a few periods apart; the recorder holds every
  // sample, but counts the state once: no state of the run more than its seq span (the serial
  // soak's recordings showed -3 missing for each run that ended so).
  EXPECT_EQ(bridge.stop(), 0) << loop.log("bridge");
  const json br = loop.summary("bridge");
  ASSERT_EQ(br["plant_runs"].size(), 1u) << br.dump(2);
  const json& pr = br["plant_runs"][0];
  EXPECT_GE(pr["missing"].get<std::int64_t>(), 0) << pr;
  EXPECT_LE(pr["repeated"].get<int>(), 3) << pr;
  if (kTimed) {
    EXPECT_EQ(pr["missing"], 0) << pr;
    EXPECT_GE(pr["repeated"].get<int>(), 1) << "the flagged last state's repeats reached the recorder" << pr;
  }
  report({"board emulator SIGKILL (pty closed)", true, after_ms, NAN, std::nullopt,
          {{"plant_exit", kExitBackendFault}, {"supervisor", sup["safe_stop_reason"]}}});
}

// The machine back after the board died: the supervisor still holds its SAFE_STOP, so the new
// plant run on the new board may not drive a single period. The board stays on its stand (it
// is released by the first COMMAND with ENABLE) until the operator's reset, and then the loop
// catches it. Before, the bridge armed the driver at activation: the fresh board was released
// under the latch, the motor stayed off and the pendulum fell before the reset (the serial soak).
TEST(Serial, ANewBoardUnderTheLatchedSafeStopStaysOnItsStandUntilTheOperatorResets) {
  SKIP_UNDER_TSAN();
  SerialLoop loop("serial_board_replaced", domains::kSerialBoardReplaced, kNearUpright);
  ASSERT_NO_FATAL_FAILURE(start_all(loop, "30"));
  sleep_ms(1500);
  loop.board->signal(SIGKILL);
  EXPECT_EQ(loop.plant->wait(10), kExitBackendFault) << loop.log("plant");
  loop.board->wait(5);
  sleep_ms(300);  // the supervisor latches SAFE_STOP on the flagged last state
  bool latched = false;
  for (const auto& e : loop.events("supervisor")) latched |= e["event"] == "mode_change" && e["to"] == "SAFE_STOP";
  ASSERT_TRUE(latched) << loop.log("supervisor");
  // The first machine's files aside; the new board and plant run write their own.
  for (const char* f : {"board-sim.jsonl", "board-sim.json", "board-sim.log", "plant.jsonl", "plant.json", "plant.log",
                        "telemetry.csv"})
    if (fs::exists(loop.path(f))) fs::rename(loop.path(f), loop.path(std::string("first.") + f));  // (a killed board leaves no summary)
  fs::remove(loop.tty());

  ASSERT_TRUE(loop.start_board()) << loop.log("board-sim");
  loop.start_bridge({"--duration", "9", "--wait-for-supervisor"});
  ASSERT_TRUE(loop.wait_for_loop_start()) << loop.log("plant");
  sleep_ms(1500);
  EXPECT_TRUE(loop.read_events_contain("plant", "safe_stop_latched")) << "the new run starts under the latch";
  EXPECT_EQ(loop.count_events("board-sim", "released"), 0) << "under SAFE_STOP the board stays on its stand";
  const std::int64_t reset_at = monotonic_ns();
  loop.supervisor->signal(SIGUSR1);  // the operator's reset
  ASSERT_NO_FATAL_FAILURE(loop.finish());

  const json s = loop.summary("plant");
  expect_upright(s);
  EXPECT_FALSE(s["fell"].get<bool>()) << s.dump(2);
  EXPECT_TRUE(loop.read_events_contain("plant", "safe_stop_cleared")) << loop.log("plant");
  std::int64_t released_at = -1;
  for (const auto& e : loop.events("board-sim"))
    if (e["event"] == "released") released_at = e["mono_ns"].get<std::int64_t>();
  ASSERT_GE(released_at, 0) << "the reset lets the loop drive: the board is released";
  EXPECT_GT(released_at, reset_at) << "released by the reset, not before it";
  EXPECT_GT(s["periods"]["safe_stop"].get<long>(), 0) << "the periods under the latch are counted";
  report({"a new board after the old one died, under the latched SAFE_STOP", !s["fell"].get<bool>(),
          double(released_at - reset_at) * 1e-6, NAN, std::nullopt,
          {{"max_abs_phi1_deg", s["max_abs_phi1_deg"]}, {"safe_stop_periods", s["periods"]["safe_stop"]}}});
}

// The machine is not the model: the board's segway has its own physics (segway-board-sim
// --plant-set) and its rider steps on mid-run (--scenario rider:...), while every host service
// keeps the config's model (50 kg). A lighter machine and a rider of 55 kg stepping on are
// within what the fixed law holds. (80 kg is not: the plant then has a second unstable mode,
// the buckling of the joint, which the 50 kg model has not; the supervisor's margin does not
// see it and the loop falls, docs/controllers.md.)
TEST(Serial, TheBoardsOwnPhysicsAndARiderSteppingOnAreHeld) {
  SKIP_UNDER_TSAN();
  SerialLoop loop("serial_rider_step", domains::kSerialRiderStep, initial_lean(5));
  ASSERT_NO_FATAL_FAILURE(start_all(loop, "10", {"--plant-set", "plant.link1.mass=23", "--scenario", "rider:t=4,m2=55"}));
  const int rc = loop.plant->wait(60);
  loop.stop_peers();
  const json s = loop.summary("plant"), b = loop.summary("board-sim"), sup = loop.summary("supervisor");
  std::printf("board: m1 23 kg, rider 50 -> 55 kg at %s s: plant exit %d, outcome %s, max |phi1| %.2f deg, final phi1 "
              "%.3f deg\n",
              b["rider_step_at"].dump().c_str(), rc, s["outcome"].get<std::string>().c_str(),
              s["max_abs_phi1_deg"].get<double>(), s["final_state"]["phi1_deg"].get<double>());
  EXPECT_EQ(rc, 0) << loop.log("plant");
  EXPECT_EQ(b["m2"].get<double>(), 55.0) << "the board's rider stepped on";
  EXPECT_NEAR(b["rider_step_at"].get<double>(), 4.0, 0.002);
  EXPECT_EQ(b["m1"].get<double>(), 23.0) << "the board integrated its own lower link";
  EXPECT_EQ(s["config_digest"], loop.summary("controller")["config_digest"]) << "the host services keep the config's model";
  EXPECT_EQ(sup["safe_stop_reason"], "");
  expect_upright(s);
}

TEST(Serial, TheBridgeStalledTheBoardWatchdogStopsTheMotorAndTheBridgeResynchronises) {
  SKIP_UNDER_TSAN();
  SerialLoop loop("serial_bridge_stalled", domains::kSerialBridgeStalled, kNearUpright);
  ASSERT_NO_FATAL_FAILURE(start_all(loop, "12"));
  sleep_ms(2000);
  // 1. The bridge stalls 300 ms while balancing: the board's 20 ms watchdog turns the motor
  //    off; after SIGCONT the bridge drops the backlog, resynchronises and balances again.
  const std::int64_t stall1 = monotonic_ns();
  loop.plant->signal(SIGSTOP);
  sleep_ms(300);
  loop.plant->signal(SIGCONT);
  sleep_ms(2500);
  // 2. SAFE_STOP latched (the controller silent > 500 ms), then the bridge stalls again:
  //    the bridge had sent the safe state (ENABLE = 0), so the motor is off and the board's
  //    watchdog disarmed: no trip; after it resumes, the latch holds.
  loop.controller->signal(SIGSTOP);
  sleep_ms(800);
  loop.controller->signal(SIGCONT);
  sleep_ms(500);
  const std::int64_t stall2 = monotonic_ns();
  loop.plant->signal(SIGSTOP);
  sleep_ms(300);
  loop.plant->signal(SIGCONT);
  ASSERT_NO_FATAL_FAILURE(loop.finish());

  const json s = loop.summary("plant"), b = loop.summary("board-sim");
  EXPECT_TRUE(s["backend_fault"].is_null()) << "a stall of the bridge is not the board's fault";
  // The board's trips by when it posted them (it runs on: its clock is the host's).
  int trips_in_stall1 = 0, trips_in_stall2 = 0;
  for (const auto& e : loop.events("board-sim")) {
    if (e["event"] != "watchdog_trip") continue;
    const std::int64_t at = e["mono_ns"].get<std::int64_t>();
    trips_in_stall1 += at >= stall1 && at < stall1 + 400'000'000;
    trips_in_stall2 += at >= stall2 && at < stall2 + 400'000'000;
  }
  EXPECT_EQ(trips_in_stall1, 1) << "the stall of a driven motor trips the board's watchdog, once";
  EXPECT_EQ(trips_in_stall2, 0) << "after the safe state (ENABLE = 0) the motor is off: nothing to guard";
  EXPECT_GE(loop.count_events("board-sim", "watchdog_clear"), 1) << "cleared by the resumed bridge's commands";
  EXPECT_GE(s["backend"]["watchdog_trips"].get<int>(), 1) << "the bridge saw the board's status";
  EXPECT_GE(s["backend"]["bridge_resyncs"].get<int>(), 3) << "the first frame and after each stall";
  // The intervals between fresh frames as the bridge took them: each stall is one of 300 ms.
  const json& gaps = s["backend"]["frame_gaps"];
  EXPECT_GE(gaps["max_us"].get<double>(), 290e3) << gaps.dump();
  EXPECT_GE(gaps["over_5_periods"].get<int>(), 2) << gaps.dump();
  EXPECT_GE(gaps["over_2_periods"].get<int>(), gaps["over_5_periods"].get<int>());
  // Phase 1 held: upright in the 2 s after the first stall.
  const double t1 = double(stall1 - loop.loop_start_ns()) * 1e-9;
  const auto rows = read_csv(loop.path("telemetry.csv"));
  double max_after_deg = 0, last_t = 0;
  bool latched_to_the_end = true;
  for (const auto& r : rows) {
    if (r[0] > t1 && r[0] < t1 + 2.3) max_after_deg = std::max(max_after_deg, std::abs(r[2]) * kDegPerRad);
    if (r[0] > rows.back()[0] - 1.0) latched_to_the_end &= (static_cast<unsigned>(r[9]) & 1u) != 0;
    last_t = r[0];
  }
  EXPECT_LT(max_after_deg, 5.0) << "the loop caught it again after the stall";
  EXPECT_GT(last_t, 11.5) << "states flowed again after the second stall";
  // Phase 2: the latch survived the bridge's stall and resync.
  EXPECT_TRUE(s["safe_stop"].get<bool>());
  EXPECT_TRUE(latched_to_the_end) << "every state of the last second flagged SAFE_STOP";
  EXPECT_FALSE(loop.read_events_contain("plant", "safe_stop_cleared"));
  report({"bridge SIGSTOP 300 ms (board watchdog), twice; the second with SAFE_STOP latched", max_after_deg < 5.0,
          NAN, max_after_deg, std::nullopt,
          {{"board_watchdog_trips", b["watchdog_trips"]}, {"stale_frames_dropped", s["backend"]["stale_frames"]},
           {"latched_after_resync", s["safe_stop"]}}});
}

TEST(Serial, TheBridgeAndTheBoardStoppedTogetherAsByTheirHostIsNobodysFaultAndTheLoopGoesOn) {
  // A host that stops running its CPUs (traced on this VM: both vCPUs idle for 15 ms) stops
  // the bridge and, with it, the kernel's delivery of the line's bytes (and here the emulated
  // board too). The bridge's wait for a frame then returns past its deadline with nothing read:
  // its own stall, not the board's silence. 12 such stops of 15 ms (over the 5-period frame
  // timeout, under the board's 20 ms watchdog), the bridge resumed first. The board stops
  // 1.5 ms before the bridge, so that the bridge is in that wait when it stops (a stop
  // elsewhere in its period is its own lateness at the next read, a rule of long standing).
  SKIP_UNDER_TSAN();
  // The shipped frame timeout, 5 periods (the other cases here allow 50); under a sanitizer
  // its slack, and only that the loop held.
  SerialLoop loop("serial_host_stall", domains::kSerialHostStall, kNearUpright);
  if (kTimed) loop.common.back() = "plant.serial.frame_timeout_periods=5";
  ASSERT_NO_FATAL_FAILURE(start_all(loop, "8"));
  sleep_ms(1500);
  for (int k = 0; k < 12; ++k) {
    loop.board->signal(SIGSTOP);
    for (const std::int64_t until = monotonic_ns() + 1'500'000; monotonic_ns() < until;) {
    }
    loop.plant->signal(SIGSTOP);
    sleep_ms(15);
    loop.plant->signal(SIGCONT);
    loop.board->signal(SIGCONT);
    sleep_ms(300 + 37 * k % 200);
  }
  ASSERT_NO_FATAL_FAILURE(loop.finish());
  const json s = loop.summary("plant");
  EXPECT_TRUE(s["backend_fault"].is_null()) << s["backend_fault"].dump();
  expect_upright(s);
  const json& gaps = s["backend"]["frame_gaps"];
  std::cout << "frame gaps: " << gaps.dump() << "\n";
  EXPECT_GE(gaps["over_5_periods"].get<int>(), 6) << "most of the stops are in the frames' intervals: " << gaps.dump();
  if (kTimed)
    EXPECT_GE(gaps["own_stalls"].get<int>(), 6) << "most stops came during the wait for a frame: " << gaps.dump();
}

TEST(Serial, ABoardOfAnotherProtocolVersionIsRefusedAtTheHandshake) {
  SerialLoop loop("serial_version", domains::kSerialVersion);
  ASSERT_TRUE(loop.start_board({"--protocol-version", "2"})) << loop.log("board-sim");
  loop.start_bridge({"--duration", "5", "--no-wait"});
  EXPECT_EQ(loop.plant->wait(20), kExitBackendFault) << loop.log("plant");
  EXPECT_EQ(loop.board->stop(), 0);
  const std::string log = loop.log("plant");
  EXPECT_NE(log.find("protocol version 2"), std::string::npos) << log;
  EXPECT_NE(log.find("version 1"), std::string::npos) << log;
  EXPECT_FALSE(loop.read_events_contain("plant", "loop_start")) << "refused before any state";
  EXPECT_TRUE(loop.read_events_contain("board-sim", "handshake_refused"));
  // The summary says so, and claims nothing of a loop that never ran.
  const json s = loop.summary("plant");
  EXPECT_EQ(s["outcome"], "backend_fault") << s.dump(2);
  EXPECT_NE(s["reason"].get<std::string>().find("the loop never started"), std::string::npos) << s["reason"];
  EXPECT_FALSE(s["stabilized"].get<bool>());
  EXPECT_FALSE(s["loop_ran"].get<bool>());
  EXPECT_TRUE(s["final_state"].is_null());
}

TEST(Serial, LockstepOrNoDeviceWithTheSerialBackendIsAConfigError) {
  SerialLoop loop("serial_config", domains::kSerialConfig);
  loop.start_plant({"--lockstep", "--backend", "serial", "--device", "/dev/null"});
  EXPECT_EQ(loop.plant->wait(20), 2);
  EXPECT_NE(loop.log("plant").find("--lockstep needs plant.backend simulated"), std::string::npos) << loop.log("plant");
  loop.start_plant({"--backend", "serial"});
  EXPECT_EQ(loop.plant->wait(20), 2);
  EXPECT_NE(loop.log("plant").find("plant.serial.device"), std::string::npos) << loop.log("plant");
  loop.start_plant({"--backend", "serial", "--device", "/dev/null", "--no-wait"});
  EXPECT_EQ(loop.plant->wait(20), 2) << "a device that is no tty is a setting refused";
  EXPECT_NE(loop.log("plant").find("/dev/null is not a tty"), std::string::npos) << loop.log("plant");
}

TEST(Serial, AnExcitedRunThroughTheBoardsSensorsIdentifiesThePlantWithinTenPercent) {
  // Issue 16's bring-up on the hardware path: the board's physics 10-30 % off the config's,
  // its sensors imperfect (8192/16384 counts per revolution, IMU noise of 2 mrad and 10 mrad/s),
  // the controller exciting it; identify reads what the bridge measured (telemetry.csv).
  SKIP_UNDER_TSAN();
  SerialLoop loop("serial_identify", domains::kSerialIdentify, initial_lean(3));
  std::vector<std::string> board = {"--imu-noise", "0.002", "--imu-rate-noise", "0.01"};
  for (const auto& a : identify_truth_args()) board.push_back(a);
  ASSERT_TRUE(loop.start_board(board)) << loop.log("board-sim");
  loop.start_supervisor();
  start_excited_controller(loop);
  loop.start_bridge({"--duration", "24", "--wait-for-supervisor"});
  ASSERT_NO_FATAL_FAILURE(loop.finish(kTimed ? 90 : 300));
  EXPECT_GT(loop.summary("controller")["excitation"]["excited_states"].get<std::uint64_t>(), 15000u);
  // 10 % is the target, asserted where the loop runs in real time (release). Under a sanitizer
  // the slowed services overrun more often and identify leaves those periods out, so the fit has
  // less data: b0 came out 12.4 % off there once (CI, ASan). It must still be near.
  expect_identified(run_identify(loop), kTimed ? 0.10 : 0.25);
}
