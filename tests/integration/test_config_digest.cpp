// One model everywhere: each service announces the digest of its model and loop config; a
// controller started on another model (here another spring stiffness) is refused by the
// plant (config_mismatch, never applied) and named by the supervisor (DEGRADED).
#include <gtest/gtest.h>

#include <string>

#include "config/config.h"
#include "dds_peer.h"
#include "fault_support.h"
#include "loop_fixture.h"
#include "segway.h"

using namespace segway::test;
using nlohmann::json;

TEST(ConfigDigest, AControllerOnAnotherModelIsRefusedByThePlantAndNamedByTheSupervisor) {
  // A hot-standby pair whose primary (id 1) loaded c0 = 150 N·m/rad instead of 100: the
  // backup, on the shared model, keeps the loop.
  Loop loop("config_digest", domains::kConfigDigest, kPair);
  loop.start_supervisor();
  std::vector<std::string> odd = loop.args(SEGWAY_CONTROLLER_BIN, "controller", {"--controller-id", "1"});
  odd.insert(odd.end(), {"--set", "plant.spring.stiffness=150"});
  loop.controller = std::make_unique<Process>(odd, loop.path("controller.log"));
  loop.start_backup();
  loop.start_plant({"--duration", "5", "--wait-for-supervisor"});
  ASSERT_TRUE(loop.wait_for_loop_start()) << loop.log("plant");

  // What the supervisor publishes on segway/safety while the odd controller answers.
  namespace sd = segway::dds;
  int degraded = 0, run = 0, named = 0;
  {
    Peer probe(loop.domain, "default", "probe", "");  // reads only
    auto* reader = probe.reader(sd::kSafetyTopic);
    sleep_ms(1000);
    segway::msg::SafetyStatus st;
    sd::fdds::SampleInfo info;
    for (const std::int64_t until = monotonic_ns() + 2000000000; monotonic_ns() < until;) {
      while (reader->take_next_sample(&st, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        run += st.mode() == segway::msg::MODE_RUN;
        degraded += st.mode() == segway::msg::MODE_DEGRADED;
        // The reason names the mismatch unless a reason the monitor checks first (late data,
        // a missed deadline held 100 ms) applies at that moment.
        if (st.mode() == segway::msg::MODE_DEGRADED &&
            std::string(st.reason().data()) == "config digest differs: controller 1")
          ++named;
      }
      sleep_ms(10);
    }
    probe.participant.delete_reader(reader);
  }
  ASSERT_NO_FATAL_FAILURE(loop.finish());

  const auto shared = segway::config::load_config(SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml", kPair);
  const std::string digest = segway::config::digest_hex(segway::config::model_digest(shared));
  const auto plant = loop.summary("plant"), sup = loop.summary("supervisor"), c1 = loop.summary("controller"),
             c2 = loop.summary("controller-backup");
  EXPECT_EQ(plant["config_digest"], digest);
  EXPECT_EQ(sup["config_digest"], digest);
  EXPECT_EQ(c2["config_digest"], digest);
  EXPECT_NE(c1["config_digest"], digest);

  // The plant: every answer of the odd controller rejected and counted, none applied.
  const int mismatched = plant["commands_rejected"]["config_mismatch"].get<int>();
  EXPECT_GT(mismatched, 0.8 * c1["commands_sent"].get<int>()) << plant.dump(2);
  EXPECT_EQ(plant["commands_applied_by_controller"].value("1", 0), 0) << plant.dump(2);
  EXPECT_GT(plant["commands_applied_by_controller"]["2"].get<int>(), (kTimed ? 0.8 : 0.4) * plant["states_published"].get<int>());
  expect_upright(plant);
  EXPECT_GT(c1["plant_digest_mismatches"].get<int>(), kTimed ? 1000 : 100) << "the odd controller saw it too";
  EXPECT_EQ(c2["plant_digest_mismatches"].get<int>(), 0);

  // The supervisor: DEGRADED, naming controller 1, and never RUN while it answers.
  // Which DEGRADED reason a status carries is timing: a late state or a missed deadline is
  // named before the digest. Under TSan 77 of 166 named it (CI, 2026-12-18): most, in the
  // release build; some, in every build.
  EXPECT_GT(named, kTimed ? degraded / 2 : degraded / 5) << "statuses on segway/safety that name the mismatched controller";
  EXPECT_GT(degraded, kTimed ? 100 : 20) << "statuses every 10 ms for 2 s";
  EXPECT_EQ(run, 0) << "no RUN while a controller runs another model";
  bool ran = false, event = false;
  for (const auto& e : loop.events("supervisor")) {
    if (e["event"] == "mode_change" && e["to"] == "RUN" && e["mono_ns"].get<std::int64_t>() > loop.loop_start_ns() + 200000000)
      ran = true;
    if (e["event"] == "config_mismatch" && e.value("controller_id", 0) == 1) event = true;
  }
  EXPECT_TRUE(event);
  EXPECT_FALSE(ran) << "no RUN while a controller runs another model";
  EXPECT_EQ(sup["safe_stop_reason"], "");
  std::printf("config digest %s; the controller on c0 = 150 (digest %s): %d commands rejected as config_mismatch, 0 "
              "applied; the backup applied %d; %d of %d DEGRADED statuses named it, %d RUN\n",
              digest.c_str(), c1["config_digest"].get<std::string>().c_str(), mismatched,
              plant["commands_applied_by_controller"]["2"].get<int>(), named, degraded, run);
}
