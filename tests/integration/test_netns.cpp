// The loop across three "hosts": each service in its own network namespace (deploy/hosts.sh),
// over UDP between them, the addresses from the command line (--address, --peer) into the one
// udp profile. Root only (network namespaces): without root or `ip netns` the cases skip.
// A link fault: the controller's veth link down for 200 ms, then up.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "clients.h"
#include "fault_support.h"
#include "loop_fixture.h"
#include "pki.h"

using namespace segway::test;
using nlohmann::json;

namespace {

/// Runs a shell command, returns its exit code.
int sh(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
}

std::string sh_out(const std::string& cmd) {
  std::string out;
  if (FILE* f = ::popen(cmd.c_str(), "r")) {
    char buf[256];
    while (std::fgets(buf, sizeof buf, f)) out += buf;
    ::pclose(f);
  }
  return out;
}

/// Why these cases cannot run here, or empty.
std::string netns_unavailable() {
  if (::geteuid() != 0) return "needs root (network namespaces)";
  if (sh("ip netns list >/dev/null 2>&1") != 0) return "`ip netns` is not available";
  const std::string probe = "segway-probe-" + std::to_string(::getpid());
  if (sh("ip netns add " + probe + " >/dev/null 2>&1") != 0) return "cannot create a network namespace here";
  sh("ip netns del " + probe);
  return "";
}

/// Three hosts of this test only (own prefix and subnet, so that a user's deploy/hosts.sh set
/// or another test is never touched), removed at the end.
struct Hosts {
  std::string prefix, subnet;
  bool up = false;
  /// outsider: a fourth host, out (.4), on the same bridge.
  Hosts(const std::string& p, const std::string& s, bool outsider = false) : prefix(p), subnet(s) {
    up = sh(script() + " up" + opts() + (outsider ? " --outsider" : "") + " >/dev/null") == 0;
  }
  ~Hosts() { sh(script() + " down" + opts() + " >/dev/null 2>&1"); }
  static std::string script() { return SEGWAY_SOURCE_DIR "/deploy/hosts.sh"; }
  std::string opts() const { return " --prefix " + prefix + " --subnet " + subnet; }
  std::string ns(const std::string& host) const { return prefix + "-" + host; }
  std::string addr(int octet) const { return subnet + "." + std::to_string(octet); }
  /// Bytes the bridge received from one host's port (rx_bytes: what crossed the "wire") or sent to it (tx_bytes).
  long long port_bytes(const std::string& host, const std::string& counter) const {
    return std::atoll(sh_out("ip netns exec " + prefix + "-net cat /sys/class/net/" + host + "/statistics/" + counter).c_str());
  }
};

/// The loop of one test with each service in its namespace.
struct NetLoop {
  Hosts hosts;
  Loop loop;
  NetLoop(const std::string& name, int domain, int subnet_octet, std::vector<std::string> sets, bool outsider = false)
      : hosts("segt" + std::to_string(domain), "10.77." + std::to_string(subnet_octet), outsider),
        loop(name, domain, std::move(sets)) {
    loop.common.insert(loop.common.end(), {"--qos-profile", "udp"});
  }
  std::vector<std::string> in(const std::string& host, int octet, std::vector<std::string> argv) const {
    std::vector<std::string> a = {"/usr/sbin/ip", "netns", "exec", hosts.ns(host)};
    a.insert(a.end(), argv.begin(), argv.end());
    a.insert(a.end(), {"--address", hosts.addr(octet)});
    for (int p = 1; p <= 3; ++p) a.insert(a.end(), {"--peer", hosts.addr(p)});
    return a;
  }
  void start(const std::string& duration) {
    loop.supervisor = std::make_unique<Process>(in("sup", 3, loop.args(SEGWAY_SUPERVISOR_BIN, "supervisor")),
                                                loop.path("supervisor.log"));
    loop.controller = std::make_unique<Process>(
        in("ctl", 2, loop.args(SEGWAY_CONTROLLER_BIN, "controller", {"--controller-id", "1"})), loop.path("controller.log"));
    const std::vector<std::string> plant = {"--duration", duration, "--wait-for-supervisor", "--telemetry",
                                            loop.path("telemetry.csv")};
    loop.plant =
        std::make_unique<Process>(in("plant", 1, loop.args(SEGWAY_PLANT_BIN, "plant", plant)), loop.path("plant.log"));
  }
};

#define SKIP_WITHOUT_NETNS()                                      \
  do {                                                            \
    const std::string why = netns_unavailable();                  \
    if (!why.empty()) GTEST_SKIP() << "network namespaces: " << why; \
  } while (0)

}  // namespace

TEST(Netns, ThreeHostsStabilizeTheFig4StateOverUdp) {
  SKIP_WITHOUT_NETNS();
  NetLoop net("netns_loop", domains::kNetnsLoop, 130, {});
  ASSERT_TRUE(net.hosts.up) << "deploy/hosts.sh up failed";
  Loop& loop = net.loop;
  net.start("8");
  ASSERT_NO_FATAL_FAILURE(loop.finish(90));
  const auto s = loop.summary("plant");
  std::cout << "plant summary (three namespaces): " << s.dump() << "\n";
  expect_upright(s);
  EXPECT_FALSE(s["safe_stop"].get<bool>());
  const int published = s["states_published"].get<int>();
  if (kTimed) {
    EXPECT_GT(published, 7200) << "the loop kept at least 90 % of its 1 kHz rate";
    // 90 % (the one-host loop test asks 95 %): two more veth hops and the bridge each way are
    // softirq work, which on this shared 2-core machine competes with everything else.
    EXPECT_GT(s["commands_applied"].get<int>(), 0.90 * published) << "nearly every state answered";
    EXPECT_LT(s["rtt_us"]["p50"].get<double>(), 1000.0) << "the median round trip fits the period";
  }
  // Everything crossed the bridge: each host's port carried the loop's traffic (≥ ~100 B per
  // sample at 1 kHz for 8 s), so nothing went by loopback or shared memory.
  for (const std::string h : {"plant", "ctl", "sup"}) {
    const long long rx = net.hosts.port_bytes(h, "rx_bytes");
    std::cout << "bridge port " << h << ": " << rx << " bytes received from the host\n";
    if (h != "sup") EXPECT_GT(rx, 60LL * published) << h;
    else EXPECT_GT(rx, 10000) << h;
  }
  const auto sup = loop.summary("supervisor");
  EXPECT_EQ(sup["safe_stop_reason"], "") << sup.dump(2);
  EXPECT_GT(sup["states_seen"].get<int>(), published / 2) << "the supervisor's host saw the states";
  std::printf("netns: rtt p50 %.0f us, p99 %.0f us, max %.0f us; %d states, %d applied\n",
              s["rtt_us"]["p50"].get<double>(), s["rtt_us"]["p99"].get<double>(), s["rtt_us"]["max"].get<double>(),
              published, s["commands_applied"].get<int>());
  RecordProperty("rtt_p50_us", std::to_string(s["rtt_us"]["p50"].get<double>()));
  RecordProperty("rtt_p99_us", std::to_string(s["rtt_us"]["p99"].get<double>()));
}

TEST(Netns, ControllerLinkDown200msIsDetectedThePlantApplies0VAndTheLoopResumes) {
  SKIP_WITHOUT_NETNS();
  NetLoop net("netns_link_down", domains::kNetnsLinkDown, 131, kNearUpright);
  ASSERT_TRUE(net.hosts.up) << "deploy/hosts.sh up failed";
  Loop& loop = net.loop;
  net.start("6");
  ASSERT_TRUE(loop.wait_for_loop_start()) << loop.log("plant");
  sleep_ms(2500);
  // The ip command itself takes 5-30 ms here (fork, exec, netlink): the link goes down somewhere
  // between its start and its return, so latencies are measured from its return (the link is
  // surely down then) and the command's duration is reported beside them.
  const std::string port = "ip -n " + net.hosts.prefix + "-net link set ctl ";
  const std::int64_t down_cmd_at = monotonic_ns();
  ASSERT_EQ(sh(port + "down"), 0);
  const std::int64_t down_at = monotonic_ns();
  sleep_ms(200);
  const std::int64_t up_cmd_at = monotonic_ns();
  ASSERT_EQ(sh(port + "up"), 0);
  const std::int64_t up_at = monotonic_ns();
  ASSERT_NO_FATAL_FAILURE(loop.finish());
  const double down_cmd_ms = double(down_at - down_cmd_at) * 1e-6, up_cmd_ms = double(up_at - up_cmd_at) * 1e-6;

  // Detected: the plant's and the supervisor's command deadline (the command topic carries no
  // liveliness lease since 2026-12-24: segway_qos.xml).
  const std::int64_t deadline_ns = 3000000, period_ns = 1000000;
  double detect_ms[2] = {NAN, NAN};
  int i = 0;
  for (const std::string who : {"plant", "supervisor"}) {
    const nlohmann::json miss = loop.first_event(who, "deadline_missed", "segway/command", down_cmd_at);
    ASSERT_FALSE(miss.is_null()) << who << " reported no missed command deadline";
    const std::int64_t missed = miss["mono_ns"].get<std::int64_t>();
    detect_ms[i++] = double(missed - down_at) * 1e-6;
    // Miss events are thinned per episode (the first 5, then 1 in 100; a new episode after
    // 50 ms without a miss), and each names its place in its episode. When misses before the
    // fault (a loaded machine) had run an episode on into it, the first event after the fault
    // may be a thinned later one: the latency bound holds for an event that was not thinned.
    const bool unthinned = miss.value("episode", 0U) <= 5;
    if (kTimed && unthinned)
      EXPECT_LE(missed - down_at, deadline_ns + 3 * period_ns)
          << who << ": from the down command's return; " << miss.dump();
    if (!unthinned)
      std::printf("%s: the first miss event after the fault is number %u of an episode that began before it\n",
                  who.c_str(), miss.value("episode", 0U));
    EXPECT_LT(missed, up_at) << who << ": reported while the link was down";
    // The link comes up somewhere inside the `ip ... up` command (12 ms once): the commands
    // may resume, and be reported, before it returns.
    EXPECT_GE(loop.first_event_ns(who, "resumed", "segway/command", up_cmd_at), 0) << who << ": resumption reported";
  }
  EXPECT_FALSE(loop.summary("plant")["safe_stop"].get<bool>()) << "a 200 ms outage is under command_loss_safe_stop_ms";
  EXPECT_GE(loop.first_event_ns("controller", "deadline_missed", "segway/state", down_cmd_at), 0)
      << "the controller's host missed the states too";

  // 0 V while stale, stale flagged, and the loop resumes.
  const auto rows = read_csv(loop.path("telemetry.csv"));
  const double t_down = double(down_cmd_at - loop.loop_start_ns()) * 1e-9, t_up = double(up_cmd_at - loop.loop_start_ns()) * 1e-9;
  long stale = 0, stale_nonzero = 0;
  double first_stale = NAN, resumed_t = NAN, max_tilt = 0;
  for (const auto& r : rows) {
    const bool is_stale = (static_cast<int>(r[9]) & 2) != 0;
    if (is_stale && r[0] >= t_down - 0.01 && r[0] <= t_up + 0.5) {
      ++stale;
      if (r[7] != 0.0) ++stale_nonzero;
      if (std::isnan(first_stale)) first_stale = r[0];
    }
    if (r[0] > t_up && std::isnan(resumed_t) && !is_stale && std::isfinite(r[8])) resumed_t = r[0];
    if (r[0] > t_down) max_tilt = std::max(max_tilt, std::abs(r[2]) * 180.0 / M_PI);
  }
  // Under a sanitizer the slowed loop overruns and publishes fewer periods of the outage.
  EXPECT_GT(stale, kTimed ? 150 : 50) << "0 V for most of the 200 ms outage";
  if (kTimed) EXPECT_LT(stale, 400) << "stale no longer than the outage and the glitches of a shared machine";
  EXPECT_EQ(stale_nonzero, 0) << "a stale period applied a voltage";
  ASSERT_TRUE(std::isfinite(resumed_t)) << "commands applied again after the link came back";
  const double resume_ms = (resumed_t - t_up) * 1e3 - up_cmd_ms;  // from the up command's return
  const double stale_after_ms = (first_stale - t_down) * 1e3;
  if (kTimed) EXPECT_LT(resume_ms, 100.0) << "the loop resumes within 100 ms of the link";
  const auto s = loop.summary("plant");
  expect_upright(s);
  std::printf(
      "netns link down 200 ms (ip link set: %.1f ms down, %.1f ms up): after the link was down, plant command "
      "deadline miss after %.1f ms, supervisor after %.1f ms; 0 V "
      "(STATE_COMMAND_STALE) from %.1f ms, %ld stale periods, commands applied again %.1f ms after the link came "
      "back; max |phi1| after %.2f deg; supervisor final mode %s\n",
      down_cmd_ms, up_cmd_ms, detect_ms[0], detect_ms[1], stale_after_ms - down_cmd_ms, stale, resume_ms,
      max_tilt, loop.summary("supervisor")["final_mode"].get<std::string>().c_str());
  report({"controller's veth link down 200 ms (netns)", s["stabilized"].get<bool>(), resume_ms, max_tilt, stale,
          {{"plant_detect_ms", detect_ms[0]}, {"supervisor_detect_ms", detect_ms[1]}}});
}

TEST(Netns, DiscoveryServerOnTheSupervisorsHostServesAllThree) {
  // The server shares its host with the supervisor: Fast DDS sends between participants of
  // one host by 127.0.0.1, so a service on dds.address listens on loopback too (it did not at
  // first: the supervisor then matched nothing).
  SKIP_WITHOUT_NETNS();
  NetLoop net("netns_discovery_server", domains::kNetnsDiscoveryServer, 132, kNearUpright);
  ASSERT_TRUE(net.hosts.up) << "deploy/hosts.sh up failed";
  Loop& loop = net.loop;
  const std::string server = net.hosts.addr(3) + ":11932";
  loop.common.insert(loop.common.end(), {"--discovery-server", server});
  Process ds({"/usr/sbin/ip", "netns", "exec", net.hosts.ns("sup"), "/usr/bin/fast-discovery-server", "-i", "0", "-l",
              net.hosts.addr(3), "-p", "11932", "-x", SEGWAY_SOURCE_DIR "/deploy/qos/discovery_server.xml"},
             loop.path("server.log"));
  sleep_ms(300);
  net.start("4");
  ASSERT_EQ(loop.plant->wait(60), 0) << loop.log("plant") << loop.log("server");
  loop.stop_peers();
  EXPECT_EQ(ds.stop(), 0);
  const auto s = loop.summary("plant");
  const int published = s["states_published"].get<int>();
  EXPECT_GT(published, kTimed ? 3000 : 1000);
  EXPECT_GT(s["commands_applied"].get<int>(), (kTimed ? 0.9 : 0.5) * published);
  expect_upright(s);
  const auto sup = loop.summary("supervisor");
  EXPECT_GT(sup["states_seen"].get<int>(), published / 2) << "the supervisor, beside the server, saw the states";
  EXPECT_GT(sup["commands_seen"].get<int>(), published / 2);
  EXPECT_EQ(sup["safe_stop_reason"], "");
}

TEST(Netns, TheSecuredLoopAcrossThreeHostsStabilizesAndOutsidersOnAFourthSeeNothing) {
  // demo.sh --security --hosts netns as a test: DDS Security between three namespaces, and on
  // a fourth host two outsiders: a supervisor without a certificate and a controller holding a
  // valid certificate of another identity CA (a complete PKI of its own).
  SKIP_WITHOUT_NETNS();
  // Near upright: a delivery stall in the saturated Fig. 4 transient across the veth pairs
  // once let that state leave the strip (docs/deployment.md); this case is about who talks.
  NetLoop net("netns_secure", domains::kNetnsSecure, 133, secured_pace(kNearUpright), /*outsider=*/true);
  ASSERT_TRUE(net.hosts.up) << "deploy/hosts.sh up --outsider failed";
  Loop& loop = net.loop;
  const std::string pki = make_pki(loop), rogue = make_pki(loop, "pki-rogue");
  loop.common.insert(loop.common.end(), {"--security-pki", pki});
  auto outsider_args = [&](const std::string& bin, const std::string& who, std::vector<std::string> extra) {
    std::vector<std::string> a = {bin, "--config", SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml", "--domain",
                                  std::to_string(loop.domain), "--qos-profile", "udp", "--events", loop.path(who + ".jsonl"),
                                  "--summary", loop.path(who + ".json")};
    a.insert(a.end(), extra.begin(), extra.end());
    return net.in("out", 4, a);
  };
  Process spy(outsider_args(SEGWAY_SUPERVISOR_BIN, "outsider-supervisor", {}), loop.path("outsider-supervisor.log"));
  Process rogue_ctl(outsider_args(SEGWAY_CONTROLLER_BIN, "outsider-controller",
                                  {"--security-pki", rogue, "--controller-id", "1"}),
                    loop.path("outsider-controller.log"));
  net.start("8");
  ASSERT_NO_FATAL_FAILURE(loop.finish(120));
  EXPECT_EQ(spy.stop(), 0) << loop.log("outsider-supervisor");
  EXPECT_EQ(rogue_ctl.stop(), 0) << loop.log("outsider-controller");

  const auto s = loop.summary("plant"), c = loop.summary("controller"), sup = loop.summary("supervisor");
  expect_upright(s);
  EXPECT_FALSE(s["safe_stop"].get<bool>());
  EXPECT_EQ(sup["safe_stop_reason"], "") << sup.dump(2);
  const int published = s["states_published"].get<int>();
  // Under a sanitizer the secured handshakes take seconds of the 8: a share is timing.
  EXPECT_GT(sup["states_seen"].get<int>(), kTimed ? published / 2 : 0) << "the secured supervisor on its host saw the states";
  if (kTimed) EXPECT_GT(s["commands_applied"].get<int>(), 0.9 * published) << "nearly every state answered";
  // The outsiders were on the wire (their discovery and handshakes out, the loop's
  // announcements in), so "nothing seen" is the security's doing, not a missing link.
  const long long out_rx = net.hosts.port_bytes("out", "rx_bytes"), out_tx = net.hosts.port_bytes("out", "tx_bytes");
  EXPECT_GT(out_rx, 10000) << "the outsiders sent onto the bridge";
  EXPECT_GT(out_tx, 10000) << "the loop's traffic reached the outsiders' host";
  // The outsiders: nothing seen, nothing written that the plant received.
  const auto spy_s = loop.summary("outsider-supervisor"), rogue_s = loop.summary("outsider-controller");
  EXPECT_EQ(spy_s["states_seen"].get<int>(), 0) << "without a certificate: no state";
  EXPECT_EQ(spy_s["commands_seen"].get<int>(), 0) << "without a certificate: no command";
  EXPECT_EQ(rogue_s["commands_sent"].get<int>(), 0) << "another CA's certificate: no state to answer";
  EXPECT_LE(s["commands_on_wire"].get<std::uint64_t>(), c["commands_sent"].get<std::uint64_t>())
      << "the plant received only the loop's controller's commands";
  std::printf("secured netns loop: %d states, %d applied, rtt p50 %.0f us; outsider host: %lld bytes out, %lld in; "
              "outsider supervisor saw %d states, the outsider controller (another CA) sent %d commands\n",
              published, s["commands_applied"].get<int>(), s["rtt_us"]["p50"].get<double>(), out_rx, out_tx,
              spy_s["states_seen"].get<int>(), rogue_s["commands_sent"].get<int>());
}

TEST(Netns, ABrowserOnAnotherHostUsesTheLivePageOfABridgeBoundToThatHostsAddress) {
  SKIP_WITHOUT_NETNS();
  ASSERT_NO_FATAL_FAILURE(require_clients());
  // The viewer's machine is a fourth host (out, .4): the bridge runs on the supervisor's host
  // and binds that host's address, as an operator who wants the page seen elsewhere must.
  NetLoop net("netns_bridge", domains::kNetnsBridge, 134, kNearUpright, /*outsider=*/true);
  ASSERT_TRUE(net.hosts.up) << "deploy/hosts.sh up --outsider failed";
  Loop& loop = net.loop;
  const int port = 18000 + domains::kNetnsBridge;
  const std::string page = "http://" + net.hosts.addr(3) + ":" + std::to_string(port) + "/";
  Process bridge(net.in("sup", 3, loop.bridge_args({"--bind", net.hosts.addr(3), "--port", std::to_string(port)})),
                 loop.path("bridge.log"));
  ASSERT_TRUE(wait_for_text(loop.path("bridge.jsonl"), "\"serving\"")) << loop.log("bridge");
  net.start("0");
  ASSERT_TRUE(loop.wait_for_loop_start()) << loop.log("plant");
  // Driving, so that the drawing moves whenever the page looks.
  Process drive(net.in("ctl", 2, loop.args(SEGWAY_DRIVE_BIN, "drive", {"--speed", "0.5"})), loop.path("drive.log"));
  const int rc = run_browser({"/usr/sbin/ip", "netns", "exec", net.hosts.ns("out")}, page, loop.path("browser.json"), "",
                             loop.path("browser.log"));
  EXPECT_EQ(rc, 0) << read_file(loop.path("browser.log"));
  drive.stop();
  EXPECT_EQ(loop.plant->stop(), 0) << loop.log("plant");
  loop.controller->stop();
  loop.supervisor->stop();
  EXPECT_EQ(bridge.stop(), 0) << loop.log("bridge");
  const auto j = loop.summary("bridge");
  EXPECT_EQ(j["live"]["address"], net.hosts.addr(3)) << j["live"];
  EXPECT_GE(j["live"]["pages_served"].get<int>(), 1) << j["live"];
  EXPECT_GE(j["live"]["clients"].get<int>(), 1) << j["live"];
  // The page's traffic crossed the wire to the viewer's host: its port on the bridge sent it
  // the page and the states (a WebSocket at ~3 kHz of frames for seconds, not a few bytes).
  const long long to_viewer = net.hosts.port_bytes("out", "tx_bytes");
  std::cout << "bridge port out: " << to_viewer << " bytes sent to the viewer's host\n";
  EXPECT_GT(to_viewer, 200000);
}
