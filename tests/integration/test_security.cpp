// DDS Security with the real processes (builtin plugins of Fast DDS 2.9.1: PKI-DH,
// Access-Permissions, AES-GCM-GMAC), the PKI made by deploy/security/make-pki.sh, the udp
// family on loopback: the secured loop stabilizes (and what it costs), an outsider without a
// certificate changes nothing, a valid identity without write permission on segway/command is
// refused, and a tampered or expired permissions document stops a service at start (exit 2).
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>
#include <tuple>

#include "dds_peer.h"
#include "fault_support.h"
#include "loop_fixture.h"
#include "pki.h"
#include "segway.h"

using namespace segway::test;
namespace sd = segway::dds;
namespace msg = segway::msg;
namespace fs = std::filesystem;

namespace {

void secure(Loop& loop, const std::string& pki) {
  loop.common.insert(loop.common.end(), {"--qos-profile", "udp", "--security-pki", pki});
}

/// The controller on the PKI `pki` in a loop of its own (`name`): refused at start, exit 2. Its log.
std::string refused_at_start(const std::string& name, int domain, const fs::path& pki) {
  Loop l(name, domain, {});
  secure(l, pki.string());
  Process controller(l.args(SEGWAY_CONTROLLER_BIN, "controller", {"--controller-id", "1"}), l.path("controller.log"));
  EXPECT_EQ(controller.wait(20), 2) << name << ": " << l.log("controller");
  const std::string log = l.log("controller");
  const auto at = log.find("config error:");
  if (at != std::string::npos) std::printf("%s: %s\n", name.c_str(), log.substr(at, log.find('\n', at) - at).c_str());
  return log;
}

/// The echoing attacker of issue 9: reads segway/state and answers every state with a
/// correct echo, controller id 1 and +24 V, until `stop`. With `pki` empty it has no
/// certificate. Returns (states it saw, commands it wrote).
std::pair<std::uint64_t, std::uint64_t> echo_attack(int domain, const sd::Network& net, const std::atomic<bool>& stop) {
  Peer p(domain, "udp", "attacker", sd::kCommandTopic, net);
  auto* reader = p.reader(sd::kStateTopic);
  auto* writer = p.writer(0);
  std::uint64_t seen = 0, sent = 0;
  msg::PlantState s;
  msg::VoltageCommand c;
  sd::fdds::SampleInfo info;
  while (!stop.load()) {
    while (reader->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      ++seen;
      c.voltage(24.0);
      c.state_seq(s.seq());
      c.state_stamp_ns(s.stamp_ns());
      c.controller_id(1);
      c.config_digest(s.config_digest());
      c.command_seq(++sent);
      writer->write(&c);
    }
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  p.participant.delete_reader(reader);
  p.participant.delete_writer(writer);
  return {seen, sent};
}

}  // namespace

TEST(Security, TheSecuredLoopStabilizesAndItsRoundTripIsMeasuredBesidePlainUdp) {
  Loop plain("security_plain", domains::kSecurityLoop, {});
  plain.common.insert(plain.common.end(), {"--qos-profile", "udp"});
  plain.start_loop("6");
  ASSERT_NO_FATAL_FAILURE(plain.finish());
  // Under a sanitizer it starts near upright, at the secured pace; the release build catches
  // Fig. 4 at 1 kHz.
  Loop loop("security_loop", domains::kSecurityLoop, secured_pace(kTimed ? std::vector<std::string>{} : kNearUpright));
  secure(loop, make_pki(loop));
  loop.start_loop("6");
  ASSERT_NO_FATAL_FAILURE(loop.finish());
  const auto p = plain.summary("plant"), s = loop.summary("plant");
  expect_upright(s);
  EXPECT_FALSE(s["safe_stop"].get<bool>());
  if (kTimed) {
    EXPECT_GT(s["commands_applied"].get<int>(), 0.9 * s["states_published"].get<int>());
    EXPECT_LT(s["rtt_us"]["p50"].get<double>(), 1000.0) << "secured, the median round trip still fits the period";
  }
  EXPECT_GT(loop.summary("supervisor")["states_seen"].get<int>(), kTimed ? 3000 : 300);
  std::printf("round trip p50/p99/max [us]: plain udp %.0f/%.0f/%.0f, DDS Security (AES-GCM) %.0f/%.0f/%.0f\n",
              p["rtt_us"]["p50"].get<double>(), p["rtt_us"]["p99"].get<double>(), p["rtt_us"]["max"].get<double>(),
              s["rtt_us"]["p50"].get<double>(), s["rtt_us"]["p99"].get<double>(), s["rtt_us"]["max"].get<double>());
  RecordProperty("secure_rtt_p50_us", std::to_string(s["rtt_us"]["p50"].get<double>()));
  RecordProperty("plain_rtt_p50_us", std::to_string(p["rtt_us"]["p50"].get<double>()));
}

namespace {
/// The echoing attacker against a secured loop for 5 s: it reads nothing, and the plant
/// applied only the controller's commands.
void expect_outsider_changes_nothing(Loop& loop, const sd::Network& outsider, const char* who) {
  secure(loop, make_pki(loop));
  ASSERT_TRUE(loop.start_running("5")) << loop.log("plant");
  std::atomic<bool> stop{false};
  std::pair<std::uint64_t, std::uint64_t> got{0, 0};
  std::thread attacker([&] { got = echo_attack(loop.domain, outsider, stop); });
  ASSERT_NO_FATAL_FAILURE(loop.finish());
  stop = true;
  attacker.join();
  const auto s = loop.summary("plant"), c = loop.summary("controller");
  EXPECT_EQ(got.first, 0u) << who << ": the outsider read no state";
  EXPECT_LE(s["commands_on_wire"].get<std::uint64_t>(), c["commands_sent"].get<std::uint64_t>())
      << "the plant received only the controller's commands";
  // What an outsider's command would be refused as (it reads no state, so it could only
  // guess): none, in every build. Every command the plant refused is one of the controller's
  // own that it did not apply: a bound from the run's own counts, in every build.
  const auto& rejected = s["commands_rejected"];
  for (const char* kind : {"non_finite", "out_of_range", "unknown_controller", "config_mismatch", "unknown_state"})
    EXPECT_EQ(rejected[kind].get<int>(), 0) << kind;
  std::uint64_t refused = 0;
  for (const auto& [kind, n] : rejected.items()) refused += n.get<std::uint64_t>();
  EXPECT_LE(refused + s["commands_applied"].get<std::uint64_t>(), c["commands_sent"].get<std::uint64_t>());
  // How many of the controller's own answers came too late (stale) or behind a newer one
  // (out of order) is timing: the sanitizer-slowed loop, or a frozen vCPU, makes more (41
  // stale once under ASan). The release build's bound only.
  if (kTimed)
    for (const char* kind : {"stale", "out_of_order"}) EXPECT_LE(rejected[kind].get<int>(), 20) << kind;
  expect_upright(s);
  std::printf("outsider %s: %llu states seen, %llu commands written; the plant received %llu commands, the "
              "controller sent %llu\n",
              who, static_cast<unsigned long long>(got.first), static_cast<unsigned long long>(got.second),
              static_cast<unsigned long long>(s["commands_on_wire"].get<std::uint64_t>()),
              static_cast<unsigned long long>(c["commands_sent"].get<std::uint64_t>()));
}
}  // namespace

TEST(Security, AnOutsiderWithoutACertificateSeesNothingAndNothingItWritesIsApplied) {
  Loop loop("security_outsider", domains::kSecurityOutsider, secured_pace(kNearUpright));
  expect_outsider_changes_nothing(loop, {}, "without a certificate");
}

TEST(Security, AnOutsiderWithACertificateOfAnotherIdentityCaSeesNothingAndNothingItWritesIsApplied) {
  // A complete PKI of its own (identity CA, permissions CA, governance and permissions for the
  // same domain and topics): valid on its side, so its participant is created, but its
  // certificate does not chain to the loop's identity CA, so every handshake fails.
  Loop loop("security_other_ca", domains::kSecurityOtherCa, secured_pace(kNearUpright));
  const std::string rogue = make_pki(loop, "pki-rogue");
  expect_outsider_changes_nothing(loop, sd::Network{{}, {}, {}, rogue, "controller"}, "with another CA's certificate");
}

TEST(Security, AServiceWithAnExpiredOrForeignIdentityCertificateIsRefusedAtStartWithExit2) {
  Loop loop("security_identity", domains::kSecurityIdentity, {});
  const std::string pki = make_pki(loop), rogue = make_pki(loop, "pki-rogue");
  // Expired: re-issued by the PKI's own identity CA, same key and subject, valid in 2020 only.
  const fs::path expired = fs::path(loop.path("pki-expired-identity"));
  fs::copy(pki, expired, fs::copy_options::recursive);
  ASSERT_EQ(expire_identity(expired.string(), "controller"), 0);
  // Foreign: the controller's certificate and key of another PKI (another identity CA).
  const fs::path foreign = fs::path(loop.path("pki-foreign-identity"));
  fs::copy(pki, foreign, fs::copy_options::recursive);
  for (const char* f : {"cert.pem", "key.pem"})
    fs::copy_file(fs::path(rogue) / "controller" / f, foreign / "controller" / f, fs::copy_options::overwrite_existing);
  for (const auto& [what, dir, reason] :
       {std::tuple{"expired", expired, "expired at Jan  2 00:00:00 2020 GMT"},
        std::tuple{"foreign", foreign, "is not signed by the identity CA"}}) {
    const std::string log = refused_at_start(std::string("security_identity_") + what, domains::kSecurityIdentity, dir);
    EXPECT_NE(log.find("config error: dds.security.pki: the identity certificate"), std::string::npos) << what << ": " << log;
    EXPECT_NE(log.find((dir / "controller/cert.pem").string()), std::string::npos) << what << ": the file is named: " << log;
    EXPECT_NE(log.find(reason), std::string::npos) << what << ": the reason is named: " << log;
  }
}

TEST(Security, EachIdentityMayWriteOnlyItsOwnTopics) {
  // Access control refuses a writer the permissions do not grant, locally, when it is created:
  // the controller may write segway/command only, the observer nothing at all. And what is
  // granted is created (the check is not refusing everything).
  Loop loop("security_grants", domains::kSecurityGrants, {});
  const std::string pki = make_pki(loop);
  auto can_write = [&](const std::string& identity, const std::string& topic_name) {
    Peer p(loop.domain, "udp", identity, topic_name, sd::Network{{}, {}, {}, pki, identity});
    try {
      p.participant.delete_writer(p.writer(0));
      return true;
    } catch (const std::runtime_error&) {
      return false;
    }
  };
  EXPECT_TRUE(can_write("controller", sd::kCommandTopic)) << "its own topic";
  EXPECT_FALSE(can_write("controller", sd::kStateTopic)) << "a controller may not pose as the plant";
  EXPECT_FALSE(can_write("controller", sd::kSafetyTopic)) << "nor as the supervisor";
  EXPECT_TRUE(can_write("plant", sd::kStateTopic));
  EXPECT_FALSE(can_write("plant", sd::kCommandTopic));
  EXPECT_TRUE(can_write("supervisor", sd::kSafetyTopic));
  EXPECT_FALSE(can_write("supervisor", sd::kCommandTopic));
  for (const std::string t : {sd::kStateTopic, sd::kCommandTopic, sd::kSafetyTopic, sd::kSetpointTopic})
    EXPECT_FALSE(can_write("observer", t)) << "the observer writes nothing: " << t;
  // Driving: only the operator (segway-drive) may write the setpoint, and it may write nothing else.
  EXPECT_TRUE(can_write("operator", sd::kSetpointTopic));
  for (const std::string who : {"plant", "controller", "supervisor"})
    EXPECT_FALSE(can_write(who, sd::kSetpointTopic)) << who << " may not drive";
  for (const std::string t : {sd::kStateTopic, sd::kCommandTopic, sd::kSafetyTopic})
    EXPECT_FALSE(can_write("operator", t)) << "the operator drives, nothing else: " << t;
}

TEST(Security, AValidIdentityWithoutWritePermissionOnCommandIsRefused) {
  Loop loop("security_observer", domains::kSecurityObserver, secured_pace(kNearUpright));
  const std::string pki = make_pki(loop);
  secure(loop, pki);
  // Under a sanitizer the services (at SCHED_FIFO) run several times slower and leave this
  // process's handshake threads little CPU: the observer gets longer, the loop runs longer.
  ASSERT_TRUE(loop.start_running(kTimed ? "5" : "14")) << loop.log("plant");
  // The observer: a certificate of the identity CA, permissions to read the three topics only.
  std::uint64_t states = 0;
  bool write_refused = false;
  {
    Peer observer(loop.domain, "udp", "observer", sd::kCommandTopic, sd::Network{{}, {}, {}, pki, "observer"});
    try {
      observer.writer(0);
    } catch (const std::runtime_error&) {
      write_refused = true;  // access control: create_datawriter is refused locally
    }
    auto* reader = observer.reader(sd::kStateTopic);
    msg::PlantState s;
    sd::fdds::SampleInfo info;
    const std::uint64_t enough = kTimed ? 200u : 20u;
    for (const std::int64_t until = monotonic_ns() + (kTimed ? 2500000000LL : 10000000000LL);
         monotonic_ns() < until && states <= enough;) {
      while (reader->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) states += info.valid_data;
      sleep_ms(5);
    }
    observer.participant.delete_reader(reader);
  }
  ASSERT_NO_FATAL_FAILURE(loop.finish());
  EXPECT_TRUE(write_refused) << "the observer may not write segway/command";
  EXPECT_GT(states, kTimed ? 200u : 20u) << "but it is a valid identity: it reads segway/state (after its handshakes)";
  const auto s = loop.summary("plant"), c = loop.summary("controller");
  EXPECT_LE(s["commands_on_wire"].get<std::uint64_t>(), c["commands_sent"].get<std::uint64_t>());
  expect_upright(s);
  std::printf("observer identity: command writer refused: %s; states read: %llu\n", write_refused ? "yes" : "no",
              static_cast<unsigned long long>(states));
}

TEST(Security, ATamperedOrExpiredPermissionsDocumentStopsTheServiceAtStartWithExit2) {
  Loop loop("security_permissions", domains::kSecurityPermissions, {});
  const std::string pki = make_pki(loop);
  // Tampered: one byte of the signed permissions changed (segway/state -> segway/statf).
  const fs::path tampered = fs::path(loop.path("pki-tampered"));
  fs::copy(pki, tampered, fs::copy_options::recursive);
  {
    std::string p7s = read_file((tampered / "controller/permissions.p7s").string());
    const auto at = p7s.find("segway/state");
    ASSERT_NE(at, std::string::npos);
    p7s[at + 11] = 'f';
    std::ofstream((tampered / "controller/permissions.p7s").string()) << p7s;
  }
  // Expired: validity in the past, properly signed by the permissions CA.
  const fs::path expired = fs::path(loop.path("pki-expired"));
  fs::copy(pki, expired, fs::copy_options::recursive);
  {
    const std::string xml = (expired / "controller/permissions.xml").string();
    const std::string cmd = "sed -i -E 's|<not_before>[^<]*</not_before><not_after>[^<]*</not_after>|"
                            "<not_before>2020-01-01T00:00:00</not_before><not_after>2020-01-02T00:00:00</not_after>|' " +
                            xml + " && cd " + expired.string() +
                            " && openssl smime -sign -in controller/permissions.xml -text -out controller/permissions.p7s "
                            "-signer permissions_ca.pem -inkey permissions_ca.key";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
  }
  for (const auto& [what, dir, reason] :
       {std::tuple{"tampered", tampered, "does not verify against the permissions CA"},
        std::tuple{"expired", expired, "expired at 2020-01-02"}}) {
    const std::string log = refused_at_start(std::string("security_start_") + what, domains::kSecurityPermissions, dir);
    EXPECT_NE(log.find("config error: dds.security.pki"), std::string::npos) << what << ": " << log;
    EXPECT_NE(log.find(reason), std::string::npos) << what << ": the reason is named: " << log;
  }
}

// The bridge on the read-only observer identity records the secured loop: it reads every topic
// (the observer's permissions grant it), writes none, and the recording holds the plant's run.
TEST(Security, TheBridgeOnTheObserverIdentityRecordsTheSecuredLoop) {
  Loop loop("security_bridge", domains::kSecurityBridge, secured_pace(kNearUpright));
  secure(loop, make_pki(loop));
  Process bridge(loop.bridge_args({"--no-live", "--record", loop.path("run.mcap")}), loop.path("bridge.log"));
  std::this_thread::sleep_for(std::chrono::seconds(1));
  loop.start_loop("4");
  ASSERT_NO_FATAL_FAILURE(loop.finish());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(bridge.stop(), 0) << loop.log("bridge");
  const auto b = loop.summary("bridge");
  EXPECT_EQ(b["outcome"], "served") << b;
  ASSERT_EQ(b["plant_runs"].size(), 1u) << b;
  EXPECT_GT(b["plant_runs"][0]["states"].get<int>(), 100) << b;
  EXPECT_GT(b["received"]["segway/command"].get<int>(), 100) << b;
  EXPECT_GT(b["received"]["segway/safety"].get<int>(), 10) << b;
  if (kTimed) EXPECT_EQ(b["plant_runs"][0]["missing"], 0) << b;
  EXPECT_EQ(b["record"]["dropped"], 0) << b;
  EXPECT_EQ(b["record"]["messages"].get<std::uint64_t>(),
            b["received"]["segway/state"].get<std::uint64_t>() + b["received"]["segway/command"].get<std::uint64_t>() +
                b["received"]["segway/safety"].get<std::uint64_t>() + b["received"]["segway/setpoint"].get<std::uint64_t>())
      << b;
  expect_upright(loop.summary("plant"));
}
