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

#include "dds/participant.h"
#include "fault_support.h"
#include "loop_fixture.h"
#include "segway.h"
#include "segwayPubSubTypes.h"

using namespace segway::test;
namespace sd = segway::dds;
namespace msg = segway::msg;
namespace fs = std::filesystem;

namespace {

/// A PKI for one domain, in the test's folder.
std::string make_pki(const Loop& loop, const std::string& name = "pki") {
  const std::string dir = loop.path(name);
  const std::string cmd = std::string(SEGWAY_SOURCE_DIR "/deploy/security/make-pki.sh ") + dir + " --domain " +
                          std::to_string(loop.domain) + " >" + loop.path(name + ".log") + " 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << read_file(loop.path(name + ".log"));
  return dir;
}

void secure(Loop& loop, const std::string& pki) {
  loop.common.insert(loop.common.end(), {"--qos-profile", "udp", "--security-pki", pki});
}

void stop_all(Loop& loop) {
  ASSERT_EQ(loop.plant->wait(60), 0) << loop.log("plant");
  EXPECT_EQ(loop.controller->stop(), 0) << loop.log("controller");
  EXPECT_EQ(loop.supervisor->stop(), 0) << loop.log("supervisor");
}

/// The echoing attacker of issue 9: reads segway/state and answers every state with a
/// correct echo, controller id 1 and +24 V, until `stop`. With `pki` empty it has no
/// certificate. Returns (states it saw, commands it wrote).
std::pair<std::uint64_t, std::uint64_t> echo_attack(int domain, const sd::Network& net, const std::atomic<bool>& stop) {
  sd::load_profiles(SEGWAY_SOURCE_DIR "/deploy/qos/segway_qos.xml");
  sd::CountingWriterListener wl(sd::kCommandTopic, nullptr);
  sd::Participant p(domain, "udp", "attacker", net);
  auto* st = p.topic(sd::kStateTopic, sd::fdds::TypeSupport(new msg::PlantStatePubSubType()));
  auto* ct = p.topic(sd::kCommandTopic, sd::fdds::TypeSupport(new msg::VoltageCommandPubSubType()));
  auto* reader = p.reader(st, "state.reader", nullptr, 0);
  auto* writer = p.writer(ct, "command.writer", &wl, 0);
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
  p.delete_reader(reader);
  p.delete_writer(writer);
  return {seen, sent};
}

}  // namespace

TEST(Security, TheSecuredLoopStabilizesAndItsRoundTripIsMeasuredBesidePlainUdp) {
  Loop plain("security_plain", 160, {});
  plain.common.insert(plain.common.end(), {"--qos-profile", "udp"});
  plain.start_loop("6");
  ASSERT_NO_FATAL_FAILURE(stop_all(plain));
  Loop loop("security_loop", 160, {});
  secure(loop, make_pki(loop));
  loop.start_loop("6");
  ASSERT_NO_FATAL_FAILURE(stop_all(loop));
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

TEST(Security, AnOutsiderWithoutACertificateSeesNothingAndNothingItWritesIsApplied) {
  Loop loop("security_outsider", 161, kNearUpright);
  secure(loop, make_pki(loop));
  loop.start_loop("5");
  ASSERT_TRUE(loop.wait_for_loop_start()) << loop.log("plant");
  std::atomic<bool> stop{false};
  std::pair<std::uint64_t, std::uint64_t> got{0, 0};
  std::thread attacker([&] { got = echo_attack(loop.domain, {}, stop); });
  ASSERT_NO_FATAL_FAILURE(stop_all(loop));
  stop = true;
  attacker.join();
  const auto s = loop.summary("plant"), c = loop.summary("controller");
  EXPECT_EQ(got.first, 0u) << "the outsider read no state";
  EXPECT_LE(s["commands_on_wire"].get<std::uint64_t>(), c["commands_sent"].get<std::uint64_t>())
      << "the plant received only the controller's commands";
  for (const auto& [kind, n] : s["commands_rejected"].items()) EXPECT_LE(n.get<int>(), 20) << kind;
  expect_upright(s);
  std::printf("outsider without a certificate: %llu states seen, %llu commands written; the plant received %llu "
              "commands, the controller sent %llu\n",
              static_cast<unsigned long long>(got.first), static_cast<unsigned long long>(got.second),
              static_cast<unsigned long long>(s["commands_on_wire"].get<std::uint64_t>()),
              static_cast<unsigned long long>(c["commands_sent"].get<std::uint64_t>()));
}

TEST(Security, AValidIdentityWithoutWritePermissionOnCommandIsRefused) {
  Loop loop("security_observer", 162, kNearUpright);
  const std::string pki = make_pki(loop);
  secure(loop, pki);
  // Under a sanitizer the services (at SCHED_FIFO) run several times slower and leave this
  // process's handshake threads little CPU: the observer gets longer, the loop runs longer.
  loop.start_loop(kTimed ? "5" : "14");
  ASSERT_TRUE(loop.wait_for_loop_start()) << loop.log("plant");
  // The observer: a certificate of the identity CA, permissions to read the three topics only.
  sd::load_profiles(SEGWAY_SOURCE_DIR "/deploy/qos/segway_qos.xml");
  std::uint64_t states = 0;
  bool write_refused = false;
  {
    sd::CountingWriterListener wl(sd::kCommandTopic, nullptr);
    sd::Participant observer(loop.domain, "udp", "observer", sd::Network{{}, {}, {}, pki, "observer"});
    auto* st = observer.topic(sd::kStateTopic, sd::fdds::TypeSupport(new msg::PlantStatePubSubType()));
    auto* ct = observer.topic(sd::kCommandTopic, sd::fdds::TypeSupport(new msg::VoltageCommandPubSubType()));
    try {
      observer.writer(ct, "command.writer", &wl, 0);
    } catch (const std::runtime_error&) {
      write_refused = true;  // access control: create_datawriter is refused locally
    }
    auto* reader = observer.reader(st, "state.reader", nullptr, 0);
    msg::PlantState s;
    sd::fdds::SampleInfo info;
    const std::uint64_t enough = kTimed ? 200u : 20u;
    for (const std::int64_t until = monotonic_ns() + (kTimed ? 2500000000LL : 10000000000LL);
         monotonic_ns() < until && states <= enough;) {
      while (reader->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) states += info.valid_data;
      sleep_ms(5);
    }
    observer.delete_reader(reader);
  }
  ASSERT_NO_FATAL_FAILURE(stop_all(loop));
  EXPECT_TRUE(write_refused) << "the observer may not write segway/command";
  EXPECT_GT(states, kTimed ? 200u : 20u) << "but it is a valid identity: it reads segway/state (after its handshakes)";
  const auto s = loop.summary("plant"), c = loop.summary("controller");
  EXPECT_LE(s["commands_on_wire"].get<std::uint64_t>(), c["commands_sent"].get<std::uint64_t>());
  expect_upright(s);
  std::printf("observer identity: command writer refused: %s; states read: %llu\n", write_refused ? "yes" : "no",
              static_cast<unsigned long long>(states));
}

TEST(Security, ATamperedOrExpiredPermissionsDocumentStopsTheServiceAtStartWithExit2) {
  Loop loop("security_permissions", 163, {});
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
  for (const auto& [what, dir] : {std::pair{"tampered", tampered}, std::pair{"expired", expired}}) {
    Loop l(std::string("security_start_") + what, 163, {});
    secure(l, dir.string());
    Process controller(l.args(SEGWAY_CONTROLLER_BIN, "controller", {"--controller-id", "1"}), l.path("controller.log"));
    EXPECT_EQ(controller.wait(20), 2) << what << ": " << l.log("controller");
    const std::string log = l.log("controller");
    EXPECT_NE(log.find("config error: dds.security.pki"), std::string::npos) << what << ": " << log;
    EXPECT_NE(log.find(std::string(what) == "tampered" ? "does not verify against the permissions CA" : "expired at 2020-01-02"),
              std::string::npos) << what << ": the reason is named: " << log;
    std::printf("%s permissions: controller exit 2: %s\n", what,
                log.substr(log.find("config error:"), log.find('\n', log.find("config error:")) - log.find("config error:")).c_str());
  }
}
