// Discovery through a Fast DDS discovery server (dds.discovery_server) instead of initial
// peers, on loopback: the loop runs through a server that dies, and a participant that joins
// while the server is down matches once it is back.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "fault_support.h"
#include "loop_fixture.h"

using namespace segway::test;
using nlohmann::json;

namespace {

constexpr const char* kServerBin = "/usr/bin/fast-discovery-server";  // fastdds-tools

/// The discovery server, as deploy/launch.sh --discovery-server starts it. `fastdds
/// discovery` is a Python wrapper around this program: killing the wrapper leaves the server.
std::unique_ptr<Process> start_server(const Loop& loop, int port, const std::string& log) {
  return std::make_unique<Process>(
      std::vector<std::string>{kServerBin, "-i", "0", "-l", "127.0.0.1", "-p", std::to_string(port), "-x",
                               SEGWAY_SOURCE_DIR "/deploy/qos/discovery_server.xml"},
      loop.path(log));
}

}  // namespace

TEST(DiscoveryServer, TheLoopRunsThroughAServerRestartAndAParticipantThatJoinedMeanwhileMatchesAfterIt) {
  ASSERT_TRUE(std::filesystem::exists(kServerBin)) << kServerBin << " (Debian package fastdds-tools)";
  const int domain = domains::kDiscoveryServer, port = 11800 + domains::kDiscoveryServer;
  Loop loop("discovery_server", domain, kPair);
  loop.common.insert(loop.common.end(),
                     {"--qos-profile", "udp", "--discovery-server", "127.0.0.1:" + std::to_string(port)});
  auto server = start_server(loop, port, "server.log");
  sleep_ms(300);
  ASSERT_TRUE(loop.start_running("9", {}, /*with_backup=*/true)) << loop.log("plant") << loop.log("server");

  // A participant that joins through a running server (the baseline).
  sleep_ms(1500);
  loop.backup->signal(SIGKILL);
  loop.backup->wait(5);
  const std::int64_t joined_up = monotonic_ns();
  Process joiner_up(loop.args(SEGWAY_CONTROLLER_BIN, "backup-joined", {"--controller-id", "2"}), loop.path("backup-joined.log"));
  sleep_ms(1000);

  // The server dies; the loop goes on (its endpoints are matched, data flows peer to peer).
  const std::int64_t server_killed = monotonic_ns();
  server->signal(SIGKILL);
  server->wait(5);
  sleep_ms(500);
  // A participant that joins while the server is down: nobody to ask.
  joiner_up.signal(SIGKILL);
  joiner_up.wait(5);
  Process joiner_down(loop.args(SEGWAY_CONTROLLER_BIN, "backup-rejoined", {"--controller-id", "2"}),
                      loop.path("backup-rejoined.log"));
  sleep_ms(1000);
  const std::int64_t restarted = monotonic_ns();
  server = start_server(loop, port, "server-restarted.log");

  ASSERT_EQ(loop.plant->wait(60), 0) << loop.log("plant");
  EXPECT_EQ(joiner_down.stop(), 0);
  EXPECT_EQ(loop.controller->stop(), 0);
  EXPECT_EQ(loop.supervisor->stop(), 0);
  EXPECT_EQ(server->stop(), 0) << read_file(loop.path("server-restarted.log"));

  const std::int64_t up_first = loop.first_event_ns("backup-joined", "first_command");
  ASSERT_GE(up_first, 0) << "a participant joining through the running server answered";
  const double join_ms = double(up_first - joined_up) * 1e-6;
  const std::int64_t down_first = loop.first_event_ns("backup-rejoined", "first_command");
  ASSERT_GE(down_first, 0) << "the participant that joined while the server was down never matched";
  EXPECT_GT(down_first, restarted) << "it matched only through the restarted server";
  const double rematch_ms = double(down_first - restarted) * 1e-6;
  if (kTimed) {
    EXPECT_LT(join_ms, 500.0) << "spawn to first command through the server";
    EXPECT_LT(rematch_ms, 1000.0) << "server restart to the waiting participant's first command";
  }

  // The loop never noticed: the primary answered every state while the server was down.
  const auto rows = read_csv(loop.path("telemetry.csv"));
  const double t_killed = double(server_killed - loop.loop_start_ns()) * 1e-9,
               t_restart = double(restarted - loop.loop_start_ns()) * 1e-9;
  long unanswered_while_down = 0, periods_down = 0;
  for (const auto& r : rows)
    if (r[0] > t_killed && r[0] < t_restart) {
      ++periods_down;
      if (std::isnan(r[8])) ++unanswered_while_down;
    }
  EXPECT_GT(periods_down, kTimed ? 1000 : 200);
  if (kTimed) EXPECT_LT(unanswered_while_down, periods_down / 20) << "the loop ran on while the server was down";
  const auto s = loop.summary("plant");
  expect_upright(s);
  EXPECT_EQ(loop.summary("supervisor")["safe_stop_reason"], "");
  std::printf(
      "discovery server: a participant joining through it answered %.0f ms after its spawn; the server killed for "
      "1.5 s: %ld of %ld states unanswered meanwhile; a participant started while it was down answered %.0f ms after "
      "the server's restart\n",
      join_ms, unanswered_while_down, periods_down, rematch_ms);
  report({"discovery server SIGKILL, restarted after 1.5 s", s["stabilized"].get<bool>(), rematch_ms, NAN,
          unanswered_while_down, {{"join_through_server_ms", join_ms}}});
}
