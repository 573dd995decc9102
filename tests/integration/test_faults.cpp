// Faults a deployment meets, with the real processes: a hot-standby pair losing its primary
// (SIGKILL, SIGSTOP), restarts of each process, and a flood of garbage commands. Each case
// prints one fault-table row and, when SEGWAY_FAULTS_OUT names a folder, appends it to
// faults.jsonl there (tools/dev/faults.sh collects them into faults.json).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <thread>

#include "dds_peer.h"
#include "fault_support.h"
#include "garbage_flood.h"
#include "loop_fixture.h"
#include "model/segway_model.h"
#include "segway.h"

using segway::test::Loop;
using segway::test::monotonic_ns;
using segway::test::Process;
using segway::test::read_csv;
using nlohmann::json;
using namespace segway::test;
using segway::kDegPerRad;

namespace {

/// What the telemetry says around a fault at plant time t_fault.
struct Around {
  double tilt_before_deg = 0;  ///< |φ1| when the fault came
  double max_tilt_after_deg = 0;  ///< max |φ1| in the 2 s after it
  long unanswered = 0;         ///< periods after the loop's first second with no new command applied
  double max_du_before = 0;    ///< largest step-to-step voltage change in the second before the fault
  double max_du_at = 0;        ///< ... in the 10 periods around the switch
};

Around around(const Loop& loop, double t_fault, double t_switch = NAN) {
  Around a;
  const auto rows = read_csv(loop.path("telemetry.csv"));
  for (std::size_t k = 1; k < rows.size(); ++k) {
    const double t = rows[k][0], phi1 = std::abs(rows[k][2]) * kDegPerRad, du = std::abs(rows[k][7] - rows[k - 1][7]);
    if (t >= 1.0 && std::isnan(rows[k][8])) ++a.unanswered;
    if (t <= t_fault) a.tilt_before_deg = phi1;
    if (t > t_fault && t < t_fault + 2.0) a.max_tilt_after_deg = std::max(a.max_tilt_after_deg, phi1);
    if (t > t_fault - 1.0 && t <= t_fault) a.max_du_before = std::max(a.max_du_before, du);
    if (std::isfinite(t_switch) && std::abs(t - t_switch) <= 0.005) a.max_du_at = std::max(a.max_du_at, du);
  }
  return a;
}

/// Failovers that are not the injected fault: a 2 ms scheduling glitch of the primary on this
/// 2-core machine is a real failover too. Each must be followed by a failback no sooner than
/// loop.failback_states (500) periods later: no flapping.
void expect_no_flapping(const std::vector<json>& sw) {
  for (std::size_t i = 1; i < sw.size(); ++i)
    if (sw[i]["failback"].get<bool>())
      EXPECT_GE(double(sw[i]["mono_ns"].get<std::int64_t>() - sw[i - 1]["mono_ns"].get<std::int64_t>()) * 1e-6, 450.0)
          << "failback " << i << " came too soon after the failover before it";
}

/// The first switch at or after t_ns.
json first_switch_after(const std::vector<json>& sw, std::int64_t t_ns) {
  for (const auto& e : sw)
    if (e["mono_ns"].get<std::int64_t>() >= t_ns) return e;
  return json();
}

/// The plant's controller_switch events after start-up. At start-up whichever controller
/// answers state 0 first is taken and the primary at once after it (priority decides while
/// nobody has failed), so the first one or two switches are the start's and are left out.
std::vector<json> switches(const Loop& loop) {
  std::vector<json> out;
  for (const auto& e : loop.events("plant"))
    if (e["event"] == "controller_switch" && e["state_seq"].get<std::uint64_t>() > 0) out.push_back(e);
  return out;
}

double plant_time(const Loop& loop, std::int64_t mono_ns) { return double(mono_ns - loop.loop_start_ns()) * 1e-9; }

/// Supervisor, the pair and the plant; returns once the loop has run `run_ms` and the
/// primary is in command (a scheduling glitch may have handed command to the backup for
/// failback_states periods).
void start_pair_and_run(Loop& loop, const std::string& duration, int run_ms) {
  ASSERT_TRUE(loop.start_running(duration, {}, /*with_backup=*/true)) << loop.log("plant");
  sleep_ms(run_ms);
  for (int i = 0; i < 60; ++i) {
    const auto sw = switches(loop);
    if (sw.empty() || sw.back()["to"] == 1) break;
    sleep_ms(50);
  }
}

}  // namespace

TEST(HotStandby, PrimaryKilledTheBackupTakesOverWithoutAFall) {
  Loop loop("standby_kill", domains::kStandbyKill, kPair);
  ASSERT_NO_FATAL_FAILURE(start_pair_and_run(loop, "8", 4000));
  const std::int64_t killed_at = monotonic_ns();
  loop.controller->signal(SIGKILL);
  sleep_ms(1000);
  ASSERT_EQ(loop.plant->wait(60), 0) << loop.log("plant");
  EXPECT_EQ(loop.backup->stop(), 0);
  EXPECT_EQ(loop.supervisor->stop(), 0);

  const auto s = loop.summary("plant");
  const auto all = switches(loop);
  expect_no_flapping(all);
  const json k = first_switch_after(all, killed_at);
  ASSERT_FALSE(k.is_null()) << "a switch after the kill";
  EXPECT_EQ(all.back(), k) << "nothing after it: the primary is dead";
  EXPECT_EQ(k["from"], 1);
  EXPECT_EQ(k["to"], 2);
  const double gap_us = k["gap_us"].get<double>();
  const double t_fault = plant_time(loop, killed_at), t_switch = plant_time(loop, k["mono_ns"].get<std::int64_t>());
  const Around a = around(loop, t_fault, t_switch);
  if (kTimed) EXPECT_LE(gap_us, 3000.0) << "within loop.command_timeout_us of the last primary command";
  const double jump = std::abs(k["voltage_after"].get<double>() - k["voltage_before"].get<double>());
  EXPECT_LE(jump, std::max(a.max_du_before, 1e-3) + 1e-9) << "the switch jumps the voltage no more than a normal step";
  // Each ran about half of the 8 s: 3000 answers each at the release build's rate; under a
  // sanitizer a share of the run's own states.
  const double share = kTimed ? 3000 : 0.2 * s["states_published"].get<double>();
  EXPECT_GT(s["commands_applied_by_controller"]["1"].get<int>(), share);
  EXPECT_GT(s["commands_applied_by_controller"]["2"].get<int>(), share);
  expect_upright(s);
  bool reported = false;
  for (const auto& e : loop.events("supervisor"))
    if (e["event"] == "standby_lost" && e["mono_ns"].get<std::int64_t>() >= killed_at && e["silent_controller"] == 1)
      reported = true;
  EXPECT_TRUE(reported) << "the supervisor reports the lost standby";
  EXPECT_EQ(loop.summary("supervisor")["safe_stop_reason"], "");
  report({"controller primary SIGKILL (hot standby)", s["stabilized"].get<bool>() && gap_us <= 3000.0, gap_us * 1e-3,
          a.max_tilt_after_deg - a.tilt_before_deg, a.unanswered,
          {{"voltage_jump_v", jump}, {"normal_step_v", a.max_du_before}}});
}

TEST(HotStandby, PrimaryStalledTheBackupTakesOverAndTheReturningPrimaryTakesBackOnce) {
  Loop loop("standby_stop", domains::kStandbyStop, kPair);
  ASSERT_NO_FATAL_FAILURE(start_pair_and_run(loop, "8", 3000));
  const std::int64_t stopped_at = monotonic_ns();
  loop.controller->signal(SIGSTOP);
  sleep_ms(300);
  const std::int64_t continued_at = monotonic_ns();
  loop.controller->signal(SIGCONT);
  ASSERT_NO_FATAL_FAILURE(loop.finish());

  const auto s = loop.summary("plant");
  const auto all = switches(loop);
  expect_no_flapping(all);
  const json over = first_switch_after(all, stopped_at), back = first_switch_after(all, continued_at);
  ASSERT_FALSE(over.is_null());
  ASSERT_FALSE(back.is_null()) << "the primary took command back";
  EXPECT_EQ(over["to"], 2);
  EXPECT_LT(over["mono_ns"].get<std::int64_t>(), continued_at);
  EXPECT_EQ(over["why"], "failover") << over.dump();
  EXPECT_EQ(back["to"], 1);
  const double back_after_ms = double(back["mono_ns"].get<std::int64_t>() - continued_at) * 1e-6;
  // The primary takes command back after loop.failback_states (500) answers in a row, or at
  // once when the backup in command misses a state meanwhile (a failover: the gate's rule,
  // tests/unit/test_command_gate.cpp). On this 2-core machine a controller answers a state
  // more than a period late about once a second, so both happen; either way once.
  const std::string why = back.value("why", "");
  if (why == "failback") {
    EXPECT_GE(back_after_ms, 500.0 * 0.9) << "only after loop.failback_states (500) answers in a row";
  } else {
    EXPECT_EQ(why, "failover") << back.dump();
    EXPECT_GT(back["gap_us"].get<double>(), 1000.0) << "the backup in command was more than a period late";
    std::printf("the backup in command missed a state %.0f ms after the primary returned: failover to the primary\n",
                back_after_ms);
  }
  const double gap_us = over["gap_us"].get<double>();
  if (kTimed) EXPECT_LE(gap_us, 3000.0);
  const double t_fault = plant_time(loop, stopped_at);
  const Around a = around(loop, t_fault, plant_time(loop, back["mono_ns"].get<std::int64_t>()));
  EXPECT_LE(std::abs(back["voltage_after"].get<double>() - back["voltage_before"].get<double>()),
            std::max(a.max_du_before, 1e-3) + 1e-9)
      << "taking command back jumps the voltage no more than a normal step";
  expect_upright(s);
  report({"controller primary SIGSTOP 300 ms (hot standby)", s["stabilized"].get<bool>() && gap_us <= 3000.0,
          gap_us * 1e-3, a.max_tilt_after_deg - a.tilt_before_deg, a.unanswered,
          {{"failback_after_ms", back_after_ms}}});
}

TEST(Restart, PrimaryOfThePairKilledAndRestartedAnswersWithin100ms) {
  Loop loop("restart_controller", domains::kRestartController, kPair);
  ASSERT_NO_FATAL_FAILURE(start_pair_and_run(loop, "6", 2500));
  const std::int64_t killed_at = monotonic_ns();
  loop.controller->signal(SIGKILL);
  loop.controller->wait(5);
  sleep_ms(150);
  const std::int64_t restarted_at = monotonic_ns();
  Process restarted(loop.args(SEGWAY_CONTROLLER_BIN, "controller-restarted", {"--controller-id", "1"}),
                    loop.path("controller-restarted.log"));
  ASSERT_EQ(loop.plant->wait(60), 0) << loop.log("plant");
  EXPECT_EQ(restarted.stop(), 0);
  EXPECT_EQ(loop.backup->stop(), 0);
  EXPECT_EQ(loop.supervisor->stop(), 0);

  const std::int64_t first_ns = loop.first_event_ns("controller-restarted", "first_command");
  ASSERT_GE(first_ns, 0) << loop.log("controller-restarted");
  const double since_start_ms = loop.first_event("controller-restarted", "first_command")["since_start_ms"].get<double>();
  const double answering_ms = double(first_ns - restarted_at) * 1e-6;
  const auto s = loop.summary("plant");
  const auto sw = switches(loop);
  expect_no_flapping(sw);
  const Around a = around(loop, plant_time(loop, killed_at));
  std::cout << "restarted controller: first command " << answering_ms << " ms after the spawn (" << since_start_ms
            << " ms after its main() began)\n";
  expect_upright(s);
  if (kTimed) EXPECT_LE(answering_ms, 100.0) << "a restarted controller answers within 100 ms of its start";
  ASSERT_GE(sw.size(), 1u) << "1 -> 2 at the kill";
  // Taking command back needs 500 answers in a row within the run: a timing property.
  if (kTimed) EXPECT_EQ(sw.back()["to"], 1) << "the restarted primary took command back";
  report({"controller primary SIGKILL + restart after 150 ms (pair)", s["stabilized"].get<bool>(), answering_ms,
          a.max_tilt_after_deg - a.tilt_before_deg, a.unanswered, {{"answering_since_main_ms", since_start_ms}}});
}

TEST(Restart, PlantKilledAndRestartedIsANewRunForControllerAndSupervisor) {
#if defined(__SANITIZE_THREAD__)
  // Under ThreadSanitizer a plant restarted right after a SIGKILL sometimes finds no peer
  // within 30 s (the release and ASan builds: ~265 ms, every run). Not understood yet; the
  // suspicion is Fast DDS's shared-memory port of the killed process (tools/dev/sanitizers).
  GTEST_SKIP() << "known to hang in discovery under TSan (tools/dev/sanitizers/README.md)";
#endif
  Loop loop("restart_plant", domains::kRestartPlant, kNearUpright);
  ASSERT_TRUE(loop.start_running("30")) << loop.log("plant");
  sleep_ms(2000);
  loop.plant->signal(SIGKILL);
  loop.plant->wait(5);
  const std::int64_t restarted_at = monotonic_ns();
  std::filesystem::rename(loop.path("plant.jsonl"), loop.path("plant-first.jsonl"));
  loop.start_plant({"--duration", "6", "--wait-for-supervisor"});
  ASSERT_NO_FATAL_FAILURE(loop.finish());

  const auto s = loop.summary("plant");
  const auto c = loop.summary("controller");
  const auto sup = loop.summary("supervisor");
  expect_upright(s);
  EXPECT_EQ(c["plant_restarts"].get<int>(), 1);
  EXPECT_EQ(c["states_backwards"].get<int>(), 0) << "the new run's seq 0 is not taken for an old state";
  EXPECT_EQ(sup["plant_restarts"].get<int>(), 1);
  EXPECT_GT(s["commands_applied"].get<int>(), int((kTimed ? 0.95 : 0.5) * s["states_published"].get<int>()));
  // From the new plant's start to its first applied command.
  const std::int64_t first_applied = loop.first_event_ns("plant", "controller_switch");
  ASSERT_GE(first_applied, 0);
  const double recovery_ms = double(first_applied - restarted_at) * 1e-6;
  const Around a = around(loop, 0.0);
  report({"plant SIGKILL + restart (new epoch)", s["stabilized"].get<bool>() && c["plant_restarts"] == 1, recovery_ms,
          NAN, a.unanswered, {{"note", "the restarted plant starts a new run from the configured initial state"}}});
}

TEST(Restart, SupervisorKilledAndRestartedTheLoopGoesOnAndALatchStaysLatched) {
  // Upright at rest (an equilibrium even at 0 V). First the loop runs on while the supervisor
  // is dead and back; then a command loss latches SAFE_STOP, the supervisor is killed and
  // restarted again, and the plant keeps the latch: a new supervisor epoch alone clears nothing.
  Loop loop("restart_supervisor", domains::kRestartSupervisor, initial_lean(0));
  ASSERT_TRUE(loop.start_running("7")) << loop.log("plant");
  sleep_ms(1000);
  loop.supervisor->signal(SIGKILL);
  loop.supervisor->wait(5);
  sleep_ms(200);
  Process second(loop.args(SEGWAY_SUPERVISOR_BIN, "supervisor-2"), loop.path("supervisor-2.log"));
  sleep_ms(1500);
  const bool latched_before = loop.read_events_contain("plant", "safe_stop_latched");
  loop.controller->signal(SIGSTOP);  // command loss > 500 ms: SAFE_STOP
  sleep_ms(800);
  loop.controller->signal(SIGCONT);
  sleep_ms(300);
  second.signal(SIGKILL);
  second.wait(5);
  sleep_ms(200);
  Process third(loop.args(SEGWAY_SUPERVISOR_BIN, "supervisor-3"), loop.path("supervisor-3.log"));
  ASSERT_EQ(loop.plant->wait(60), 0) << loop.log("plant");
  EXPECT_EQ(loop.controller->stop(), 0);
  EXPECT_EQ(third.stop(), 0);

  EXPECT_FALSE(latched_before) << "the loop went on while the supervisor was dead and restarted";
  const auto s = loop.summary("plant");
  EXPECT_TRUE(s["safe_stop"].get<bool>()) << "still latched after the supervisor's restart";
  EXPECT_FALSE(loop.read_events_contain("plant", "safe_stop_cleared"));
  report({"supervisor SIGKILL + restart (loop running, then with SAFE_STOP latched)",
          !latched_before && s["safe_stop"].get<bool>() && !s["fell"].get<bool>(), NAN, NAN, std::nullopt,
          {{"note", "the loop needs no supervisor to run; a latched SAFE_STOP survives its restart"}}});
}

TEST(Restart, PeersKilledAgainAndAgainAtAnyInstantNeverTakeThePlantDown) {
  // A peer may die at any instant, and the plant must outlive it. The supervisor and the
  // standby controller (both read the states the plant writes; both write to it) are killed
  // and restarted, in turn, every 60-200 ms for 20 s. Every process runs at normal priority,
  // as on a machine without real-time rights: the scheduler then preempts a peer anywhere, so
  // a kill finds it in the middle of something most often. With data-sharing on
  // (dds.data_sharing), Fast DDS 2.9.1 ended the plant in 2 runs of 3 of this case (after 144
  // and 92 kills): a reader killed while its listener held its notification lock left the lock
  // held, and the plant threw "Interprocess mutex timeout when locking" (docs/faults.md, "A
  // killed reader").
  // Over UDP, nothing of a peer's is locked in the plant.
  Loop loop("peers_killed", domains::kReadersKilled, kPair);
  loop.normal_priority = true;
  ASSERT_NO_FATAL_FAILURE(start_pair_and_run(loop, "26", 1000));
  std::mt19937 rng(20261223);
  std::uniform_int_distribution<int> pause_ms(60, 200);
  int kills = 0;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < until && loop.plant->wait(0) == -1) {
    sleep_ms(pause_ms(rng));
    const bool supervisor = kills % 2 == 0;
    std::unique_ptr<Process>& victim = supervisor ? loop.supervisor : loop.backup;
    victim->signal(SIGKILL);
    victim->wait(5);
    ++kills;
    const std::string who = (supervisor ? "supervisor-" : "controller-backup-") + std::to_string(kills);
    victim = std::make_unique<Process>(
        loop.args(supervisor ? SEGWAY_SUPERVISOR_BIN : SEGWAY_CONTROLLER_BIN, who,
                  supervisor ? std::vector<std::string>{} : std::vector<std::string>{"--controller-id", "2"}),
        loop.path(who + ".log"));
  }
  ASSERT_EQ(loop.plant->wait(60), 0) << "the plant ended after " << kills << " kills: " << loop.log("plant");
  loop.stop_peers();
  EXPECT_GE(kills, 60) << "20 s of kills every 60-200 ms";
  const auto s = loop.summary("plant");
  expect_upright(s);
  EXPECT_FALSE(s["safe_stop"].get<bool>()) << "the primary answered throughout";
  report({"supervisor and standby controller SIGKILLed and restarted, in turn, every 60-200 ms for 20 s "
          "(every process at normal priority)",
          s["stabilized"].get<bool>() && !s["fell"].get<bool>(), NAN, NAN, std::nullopt,
          {{"kills", kills}, {"note", "no peer's death, at any instant, ends the plant"}}});
}

namespace {
/// Writes garbage to segway/command at `hz` until `stop` (tools/segway_flood/garbage_flood.h):
/// NaN, 1e9 V, wrong echoes, unlisted and impersonated ids — everything the plant must reject.
void flood(int domain, const std::string& profile, double hz, const std::atomic<bool>& stop, std::uint64_t& sent) {
  Peer rogue(domain, profile, "flood", segway::dds::kCommandTopic);
  sent = segway::flood::garbage_flood(rogue.writer(3000000, 1000000), hz, [&] { return stop.load(); });
}

struct RunStats {
  double unanswered_fraction, p99_us;
  json rejected;
};
RunStats run_udp_loop(const std::string& name, int domain, bool with_flood, std::uint64_t* flood_sent = nullptr) {
  Loop loop(name, domain, {});
  loop.common.insert(loop.common.end(), {"--qos-profile", "udp"});
  loop.start_loop("8");
  std::atomic<bool> stop{false};
  std::uint64_t sent = 0;
  std::thread attacker;
  if (with_flood) attacker = std::thread([&] { flood(domain, "udp", 10000.0, stop, sent); });
  EXPECT_EQ(loop.plant->wait(60), 0) << loop.log("plant");
  stop.store(true);
  if (attacker.joinable()) attacker.join();
  loop.stop_peers();
  if (flood_sent) *flood_sent = sent;
  const auto s = loop.summary("plant");
  expect_upright(s);
  const double published = s["states_published"].get<double>();
  return {1.0 - s["commands_applied"].get<double>() / published, s["rtt_us"]["p99"].get<double>(),
          s["commands_rejected"]};
}
}  // namespace

TEST(Hostile, AGarbageFloodAt10kHzLeavesTheLoopAsItIs) {
  const RunStats quiet = run_udp_loop("flood_baseline", domains::kFloodBaseline, false);
  std::uint64_t sent = 0;
  const RunStats flooded = run_udp_loop("flood", domains::kFlood, true, &sent);
  std::cout << "without flood: unanswered " << quiet.unanswered_fraction << ", p99 " << quiet.p99_us
            << " us; with " << sent << " garbage commands (~" << sent / 8.0 << " /s): unanswered "
            << flooded.unanswered_fraction << ", p99 " << flooded.p99_us << " us; rejected " << flooded.rejected.dump()
            << "\n";
  EXPECT_GT(sent, kTimed ? 50000u : 5000u) << "the flood ran at several kHz";
  if (kTimed) {
    EXPECT_LE(flooded.unanswered_fraction, 0.001);
    EXPECT_LE(flooded.p99_us, 1.5 * quiet.p99_us);
  }
  for (const char* kind : {"non_finite", "out_of_range", "unknown_state", "unknown_controller"})
    EXPECT_GT(flooded.rejected[kind].get<int>(), kTimed ? 5000.0 : double(sent) / 40)  // a quarter of the flood each
        << kind << ": every rejected sample counted by kind";
  report({"garbage flood on segway/command at 10 kHz (udp)",
          flooded.unanswered_fraction <= 0.001 && flooded.p99_us <= 1.5 * quiet.p99_us, NAN, NAN,
          long(std::lround(flooded.unanswered_fraction * 8000)),
          {{"p99_us", flooded.p99_us}, {"p99_us_without", quiet.p99_us}, {"garbage_sent", sent},
           {"rejected", flooded.rejected}}});
}

TEST(Hostile, NonFiniteAndBackwardsStatesAreRefusedAndCounted) {
  // A rogue plant: good states, then NaN ones, and a stream that jumps back in seq within one
  // plant epoch. The controller answers none of the bad ones; both count them by kind.
  Loop loop("bad_states", domains::kBadStates, {});
  loop.start_supervisor();
  loop.start_controller();
  {
    Peer rogue(88, "default", "rogue-plant", segway::dds::kStateTopic);
    auto* writer = rogue.writer(3000000);
    for (int i = 0; i < 200 && rogue.listener.counters.matched.load() < 2; ++i) sleep_ms(10);
    ASSERT_GE(rogue.listener.counters.matched.load(), 2) << "controller and supervisor matched";
    segway::msg::PlantState st;
    st.plant_epoch(42);
    std::uint64_t seq = 0;
    auto send = [&](std::uint64_t s, double phi1) {
      st.seq(s);
      st.stamp_ns(monotonic_ns());
      st.phi()[1] = phi1;
      writer->write(&st);
      sleep_ms(2);
    };
    for (int i = 0; i < 100; ++i) send(seq++, 0.01);                                     // good
    for (int i = 0; i < 30; ++i) send(seq++, std::numeric_limits<double>::quiet_NaN());  // non-finite
    for (int i = 0; i < 40; ++i) send(50 + std::uint64_t(i % 20), 0.01);                 // backwards
    for (int i = 0; i < 20; ++i) send(seq++, 0.01);                                      // good again
    sleep_ms(100);
  }
  loop.stop_peers();
  const auto c = loop.summary("controller");
  const auto sup = loop.summary("supervisor");
  std::cout << "controller: " << c.dump() << "\nsupervisor refused: " << sup["states_refused"].dump() << "\n";
  EXPECT_EQ(c["states_rejected"].get<int>(), 30);
  EXPECT_EQ(c["states_backwards"].get<int>(), 40);
  EXPECT_EQ(c["commands_sent"].get<int>(), 120) << "only the good states were answered";
  EXPECT_EQ(sup["states_refused"]["non_finite"].get<int>(), 30);
  EXPECT_EQ(sup["states_refused"]["backwards"].get<int>(), 40);
  report({"states with NaN and a stream jumping back in seq (rogue plant)",
          c["states_rejected"] == 30 && c["states_backwards"] == 40 && c["commands_sent"] == 120, NAN, NAN, std::nullopt,
          {{"refused_by_controller", c["states_rejected"].get<int>() + c["states_backwards"].get<int>()},
           {"refused_by_supervisor", sup["states_refused"]}}});
}

TEST(Hostile, ASecondWriterWithAListedIdIsSeenAsStatesAnsweredTooOften) {
  // Without DDS Security anyone may write segway/command with a listed controller id and a
  // correct echo: the plant's rules cannot tell it from the controller, but the supervisor sees
  // each state answered twice with one controller configured, and says so (DEGRADED).
  Loop loop("hostile_second_writer", domains::kHostileSecondWriter, kNearUpright);
  ASSERT_TRUE(loop.start_running("4")) << loop.log("plant");
  sleep_ms(1000);
  Process twin(loop.args(SEGWAY_CONTROLLER_BIN, "controller-twin", {"--controller-id", "1"}), loop.path("controller-twin.log"));
  ASSERT_EQ(loop.plant->wait(60), 0) << loop.log("plant");
  EXPECT_EQ(twin.stop(), 0);
  loop.stop_peers();
  const json sup = loop.summary("supervisor");
  // How long the twin wrote is timing (its start-up under a sanitizer takes a second or more):
  // the release build's bounds; in every build, that it was seen and DEGRADED.
  EXPECT_GT(sup["states_answered_too_often"].get<int>(), kTimed ? 500 : 0) << sup.dump(2);
  EXPECT_GT(sup["mode_seconds"]["DEGRADED"].get<double>(), kTimed ? 2.0 : 0.0) << "DEGRADED while the twin writes" << sup.dump(2);
  // The reason is said while the supervisor is DEGRADED for it. Under a sanitizer the two
  // controllers' start-up can starve the loop into a SAFE_STOP first (no valid command for
  // 500 ms: a TSan run of CI, 2026-12-18), and a latched SAFE_STOP keeps its own reason: then
  // the count above is what says the twin was seen. In the release build, always the reason.
  const std::string log = loop.log("supervisor");
  const bool latched_first = !sup["safe_stop_reason"].get<std::string>().empty();
  if (kTimed || !latched_first)
    EXPECT_NE(log.find("answered 2 times, 1 controllers configured"), std::string::npos) << log;
  if (kTimed) EXPECT_FALSE(latched_first) << sup.dump(2);
  report({"a second command writer with a listed id (no security)", true, NAN, NAN, std::nullopt,
          {{"states_answered_too_often", sup["states_answered_too_often"]}}});
}
