// The three processes over Fast DDS: lockstep equals the offline simulation, real time at
// 1 kHz stabilizes from the Fig. 4 state under the voltage bound, SIGSTOP of the controller
// is seen as a missed deadline, a state outside the strip makes the supervisor stop the motor.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "config/config.h"
#include "control/law_factory.h"
#include "fault_support.h"
#include "loop_fixture.h"
#include "proc_tasks.h"
#include "sim/sampled_loop.h"

using segway::test::Loop;
using segway::test::read_csv;
using segway::test::read_file;
using segway::test::kTimed;
using segway::test::expect_upright;
using segway::test::initial_lean;

namespace {

// The demo's configuration as shipped: maxdoa catches the Fig. 4 state with |u| <= 24 V
// (the paper's pole placement at -3 needs 57 V there; see docs/paper-reproduction.md).
const std::vector<std::string> kDemo = {};

/// Under chrt (as the tests, launch.sh and the units run the services) every thread inherits
/// SCHED_FIFO; the file writers must leave it (one formatting telemetry rows held off the
/// thread that receives the commands), and the threads that run the loop must keep it. With
/// dds.housekeeping_normal so must Fast DDS's own threads (its timed-event thread, woken by every
/// sample's deadline and liveliness timers: docs/performance.md): then only the loop's threads
/// are real-time: the plant's loop (its main thread) and the two Fast DDS threads that deliver
/// its commands and statuses; the controller's main thread and the one that runs the law.
void expect_real_time_only_where_it_belongs(const Loop& loop, bool housekeeping_normal = false) {
  using segway::test::tasks_of;
  for (const std::string who : {"plant", "controller"}) {
    const pid_t pid = who == "plant" ? loop.plant->pid() : loop.controller->pid();
    std::set<std::string> writers;
    std::string fifo, all;
    int fifo_threads = 0, threads = 0;
    for (const auto& t : tasks_of(pid)) {
      ++threads;
      all += " " + t.name + (t.policy == 1 ? "(FIFO)" : "");
      if (t.policy == 1) {
        ++fifo_threads;
        fifo += " " + std::to_string(t.tid) + " (" + t.name + ")";
      }
      if (t.name == "telemetry" || t.name == "events" || t.name == "log") {
        writers.insert(t.name);
        EXPECT_EQ(t.policy, 0) << who << "'s " << t.name << " writer runs at SCHED_OTHER";
      }
      if (t.tid == pid) EXPECT_EQ(t.policy, 1) << who << "'s main thread (the plant's loop) stays SCHED_FIFO";
    }
    EXPECT_TRUE(writers.count("events") && writers.count("log")) << who << ": the writers are named";
    if (who == "plant") EXPECT_TRUE(writers.count("telemetry"));
    if (housekeeping_normal) {
#if defined(__SANITIZE_THREAD__)
      const int sanitizer = 1;  // ThreadSanitizer's background thread, started before main() under chrt
#else
      const int sanitizer = 0;
#endif
      EXPECT_LE(fifo_threads, (who == "plant" ? 3 : 2) + sanitizer)
          << who << ": SCHED_FIFO only for the loop's threads, not Fast DDS's own; FIFO:" << fifo << " of " << threads;
      // At SCHED_OTHER: the writers (events, log; the plant's telemetry) and at least three
      // of Fast DDS's own: its timed-event thread and the two discovery receive threads (a
      // data-sharing reader, with dds.data_sharing on, adds a listener thread of its own).
      EXPECT_GE(threads - fifo_threads, (who == "plant" ? 3 : 2) + 3)
          << who << ": Fast DDS's own threads and the writers at SCHED_OTHER;" << all;
    } else {
      EXPECT_GE(fifo_threads, 4) << who << ": by default Fast DDS's threads keep the process's class;" << fifo;
    }
  }
  int law_tid = 0;
  for (const auto& e : loop.events("controller"))
    if (e["event"] == "control_thread") law_tid = e["tid"].get<int>();
  ASSERT_NE(law_tid, 0) << "the controller reports the thread that runs its law";
  EXPECT_EQ(segway::test::task_sched(loop.controller->pid(), law_tid).policy, 1) << "the law runs at SCHED_FIFO";
}

}  // namespace

TEST(Lockstep, OverDdsEqualsTheOfflineSimulation) {
  Loop loop("lockstep", domains::kLockstep, kDemo);
  loop.start_controller();
  loop.start_plant({"--lockstep", "--duration", "3"});
  ASSERT_EQ(loop.plant->wait(120), 0) << loop.log("plant");
  loop.controller->stop();
  const auto rows = read_csv(loop.path("telemetry.csv"));
  ASSERT_EQ(rows.size(), 3001u);

  // The same scenario offline: same config, same law, same sampled loop.
  const auto cfg = segway::config::load_config(SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml", kDemo);
  const segway::SegwayModel model(cfg.plant);
  const auto law = segway::make_control_law(model, cfg.controller);
  segway::Simulator sim(model, cfg.simulation);
  sim.reset(0.0, cfg.initial_state);
  std::vector<segway::LoopSample> offline;
  segway::run_sampled_loop(sim, *law, cfg.loop.period_us * 1e-6, 3000, true,
                           [&](const segway::LoopSample& s) { offline.push_back(s); });
  ASSERT_EQ(offline.size(), rows.size());
  double worst = 0;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    EXPECT_NEAR(rows[k][0], offline[k].t, 1e-12);
    for (int i = 0; i < 6; ++i) worst = std::max(worst, std::abs(rows[k][1 + i] - offline[k].x[i]));
  }
  EXPECT_LT(worst, 1e-9) << "largest state difference between DDS lockstep and offline";
  char worst_text[32];
  std::snprintf(worst_text, sizeof worst_text, "%.3g", worst);
  RecordProperty("max_state_difference", worst_text);
  std::cout << "lockstep vs offline: largest state difference " << worst_text << "\n";
  const auto s = loop.summary("plant");
  EXPECT_EQ(s["states_published"].get<int>(), 3001);
  EXPECT_GE(s["commands_applied"].get<int>(), 3000);  // the last state may be answered too
}

TEST(RealTime, WithHousekeepingNormalOnlyTheLoopsThreadsAreRealTimeAndTheLoopHolds) {
  if (segway::test::rt_prefix().empty()) GTEST_SKIP() << "needs SCHED_FIFO (root or CAP_SYS_NICE)";
  std::vector<std::string> sets = segway::test::kNearUpright;
  sets.push_back("dds.housekeeping_normal=true");
  Loop loop("real_time_housekeeping", domains::kRealTimeHousekeeping, sets);
  ASSERT_TRUE(loop.start_running("4")) << loop.log("plant");
  std::this_thread::sleep_for(std::chrono::seconds(1));
  expect_real_time_only_where_it_belongs(loop, true);
  ASSERT_NO_FATAL_FAILURE(loop.finish());
  const auto s = loop.summary("plant");
  expect_upright(s);
  EXPECT_FALSE(s["safe_stop"].get<bool>());
  const int published = s["states_published"].get<int>();
  EXPECT_GT(s["commands_applied"].get<int>(), (kTimed ? 0.95 : 0.5) * published) << "nearly every state answered";
}

TEST(RealTime, ThreeProcessesStabilizeTheFig4StateWithTheVoltageBound) {
  Loop loop("real_time", domains::kRealTime, kDemo);
  ASSERT_TRUE(loop.start_running("10")) << loop.log("plant");
  std::this_thread::sleep_for(std::chrono::seconds(1));
  if (!segway::test::rt_prefix().empty()) expect_real_time_only_where_it_belongs(loop);
  ASSERT_NO_FATAL_FAILURE(loop.finish());
  const auto s = loop.summary("plant");
  std::cout << "plant summary: " << s.dump() << "\n";
  expect_upright(s);
  // How the run ended: upright and at rest in the release build; under a sanitizer, never fallen.
  if (kTimed) EXPECT_EQ(s["outcome"], "stabilized") << s["reason"];
  EXPECT_NE(s["outcome"], "fell") << s["reason"];
  EXPECT_TRUE(s["loop_ran"].get<bool>());
  EXPECT_FALSE(s["safe_stop"].get<bool>());
  EXPECT_LT(s["max_abs_phi1_deg"].get<double>(), 20.0);
  EXPECT_NEAR(s["final_state"]["t"].get<double>(), 10.0, 1e-9);
  EXPECT_EQ(loop.summary("controller")["outcome"], "served");
  // A period skipped after an overrun is integrated but not published; on a shared 2-core
  // machine a few hundred per 10 s happen (reported, not hidden).
  // The rate, the answered share and the round trip are the release build's targets; under a
  // sanitizer the loop only has to have run and been answered.
  const int published = s["states_published"].get<int>();
  EXPECT_GT(published, kTimed ? 9000 : 1000) << "the loop kept at least 90 % of its 1 kHz rate";
  EXPECT_GT(s["commands_applied"].get<int>(), (kTimed ? 0.95 : 0.5) * published) << "nearly every state answered";
  EXPECT_EQ(s["rtt_us"]["count"].get<int>(), s["commands_applied"].get<int>());
  RecordProperty("loop_overruns", std::to_string(s["loop_overruns"].get<int>()));
  if (kTimed) EXPECT_LT(s["rtt_us"]["p50"].get<double>(), 1000.0) << "the median round trip fits the period";
  RecordProperty("rtt_p50_us", std::to_string(s["rtt_us"]["p50"].get<double>()));
  RecordProperty("rtt_p99_us", std::to_string(s["rtt_us"]["p99"].get<double>()));
  RecordProperty("rtt_max_us", std::to_string(s["rtt_us"]["max"].get<double>()));
  // The voltage bound was in force: the applied voltage never exceeded u0.
  for (const auto& r : read_csv(loop.path("telemetry.csv"))) ASSERT_LE(std::abs(r[7]), 24.0 + 1e-12);
  const auto sup = loop.summary("supervisor");
  EXPECT_EQ(sup["safe_stop_reason"], "") << sup.dump(2);
  EXPECT_EQ(sup["outcome"], "served");
  EXPECT_LT(sup["max_margin"].get<double>(), 0.8) << "the Fig. 4 state starts at margin 0.74 and only recovers";
}

TEST(Deadline, SigstopOfTheControllerIsAMissedDeadlineAndTheLoopResumes) {
  Loop loop("deadline", domains::kDeadline, kDemo);
  ASSERT_TRUE(loop.start_running("10")) << loop.log("plant");
  // Let the loop run for 4 s, then stall the controller for 200 ms.
  std::this_thread::sleep_for(std::chrono::milliseconds(4000));
  const std::int64_t stopped_at = segway::test::monotonic_ns();
  loop.controller->signal(SIGSTOP);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const std::int64_t continued_at = segway::test::monotonic_ns();
  loop.controller->signal(SIGCONT);
  ASSERT_NO_FATAL_FAILURE(loop.finish());

  const std::int64_t deadline_ns = 3000000, period_ns = 1000000;
  for (const std::string who : {"plant", "supervisor"}) {
    const nlohmann::json miss = loop.first_event(who, "deadline_missed", "segway/command", stopped_at);
    ASSERT_FALSE(miss.is_null()) << who << " reported no missed command deadline";
    const std::int64_t missed = miss["mono_ns"].get<std::int64_t>();
    const double latency_ms = double(missed - stopped_at) * 1e-6;
    std::cout << who << ": command deadline miss reported " << latency_ms << " ms after SIGSTOP\n";
    RecordProperty(who + "_miss_report_ms", std::to_string(latency_ms));
    // Miss events are thinned per episode (the first 5, then 1 in 100; a new episode after
    // 50 ms without a miss), and each names its place in it. When misses just before the stall
    // (a loaded machine) ran an episode on into it, the first event after SIGSTOP may be a
    // thinned later one, even after SIGCONT: when and whether it came inside the stall says
    // nothing then (the same rule as Netns.ControllerLinkDown...).
    if (miss.value("episode", 0U) <= 5) {
      if (kTimed) EXPECT_LE(missed - stopped_at, deadline_ns + 3 * period_ns) << who << ": " << miss.dump();
      EXPECT_LT(missed, continued_at) << who << ": reported while the controller was stopped";
    } else {
      std::printf("%s: the first miss event after SIGSTOP is number %u of an episode that began before it\n",
                  who.c_str(), miss.value("episode", 0U));
    }
    EXPECT_GE(loop.first_event_ns(who, "resumed", "segway/command", continued_at), 0) << who << ": the events show the resumption";
  }
  // The supervisor went DEGRADED and came back to RUN; the plant never latched SAFE_STOP.
  // DEGRADED during the stall (it may already have been, for a deadline missed just before
  // it), and RUN again after SIGCONT.
  bool degraded = false, back_to_run = false;
  std::string mode = "DEGRADED";  // the supervisor starts "waiting for the plant"
  for (const auto& e : loop.events("supervisor")) {
    if (e["event"] != "mode_change") continue;
    const std::int64_t t = e["mono_ns"].get<std::int64_t>();
    if (t >= stopped_at && mode == "DEGRADED") degraded = true;  // it was DEGRADED into the stall
    mode = e["to"].get<std::string>();
    if (mode == "DEGRADED" && t >= stopped_at && t <= continued_at) degraded = true;
    if (degraded && mode == "RUN" && t >= continued_at) back_to_run = true;
  }
  EXPECT_TRUE(degraded);
  EXPECT_TRUE(back_to_run);
  const auto s = loop.summary("plant");
  // Counts of a stall are timing: the release build's bounds; under a sanitizer, that there were any.
  EXPECT_GT(s["deadline_misses"]["segway/command"].get<int>(), kTimed ? 10 : 0) << "a 200 ms stall is many 3 ms deadlines";
  EXPECT_GT(s["stale_periods"].get<int>(), kTimed ? 150 : 0) << "0 V while the controller was stopped";
  expect_upright(s);
}

TEST(Supervisor, StateOutsideTheStripLatchesSafeStopAndThePlantObeys) {
  // φ1 = 40° is beyond φ1⁰ = 28.1°: no admissible voltage can bring it back.
  Loop loop("safe_stop", domains::kSafeStop, initial_lean(40));
  loop.start_loop("1.5");
  ASSERT_NO_FATAL_FAILURE(loop.finish());
  const auto sup = loop.summary("supervisor");
  EXPECT_EQ(sup["final_mode"], "SAFE_STOP");
  EXPECT_NE(sup["safe_stop_reason"].get<std::string>().find("controllability strip"), std::string::npos) << sup.dump();
  EXPECT_EQ(sup["outcome"], "safe_stop");
  const auto s = loop.summary("plant");
  EXPECT_TRUE(s["safe_stop"].get<bool>());
  // The supervisor's stop ended the run (the motor off by its order), whether or not the
  // segway then fell: exit 0 above, and it says so.
  EXPECT_EQ(s["outcome"], "safe_stop") << s["reason"];
  EXPECT_FALSE(s["stabilized"].get<bool>());
  // From the latch on, the plant applies 0 V.
  const auto rows = read_csv(loop.path("telemetry.csv"));
  const auto latched =
      std::find_if(rows.begin(), rows.end(), [](const auto& r) { return (static_cast<int>(r[9]) & 1) != 0; });
  const auto first_stop = static_cast<std::size_t>(latched - rows.begin());
  ASSERT_LT(first_stop, rows.size());
  if (kTimed) EXPECT_LT(first_stop, 200u) << "latched within 200 ms";
  for (std::size_t k = first_stop; k < rows.size(); ++k) ASSERT_EQ(rows[k][7], 0.0) << "row " << k;
}

TEST(Supervisor, CommandLossLatchesSafeStopUntilTheOperatorResets) {
  // Exactly upright (an equilibrium even at 0 V, so nothing falls while latched); the
  // controller stalls for 800 ms (> command_loss_safe_stop_ms = 500): SAFE_STOP latches and
  // stays latched after the controller is back, until SIGUSR1.
  Loop loop("safe_stop_reset", domains::kSafeStopReset, initial_lean(0));
  ASSERT_TRUE(loop.start_running("6")) << loop.log("plant");
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  loop.controller->signal(SIGSTOP);
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  loop.controller->signal(SIGCONT);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // still latched
  const std::int64_t reset_at = segway::test::monotonic_ns();
  loop.supervisor->signal(SIGUSR1);
  ASSERT_NO_FATAL_FAILURE(loop.finish());

  const std::int64_t latched = loop.first_event_ns("plant", "safe_stop_latched");
  std::int64_t cleared = -1;  // the last one
  for (const auto& e : loop.events("plant"))
    if (e["event"] == "safe_stop_cleared") cleared = e["mono_ns"].get<std::int64_t>();
  ASSERT_GE(latched, 0) << "the plant latched SAFE_STOP";
  ASSERT_GE(cleared, 0) << "the reset cleared it";
  EXPECT_GE(cleared, reset_at) << "not before the operator's reset, although the controller was back 1 s earlier";
  const auto s = loop.summary("plant");
  EXPECT_FALSE(s["safe_stop"].get<bool>());
  expect_upright(s);
  EXPECT_NE(loop.summary("supervisor")["safe_stop_reason"].get<std::string>().find("no valid command"), std::string::npos);
}
