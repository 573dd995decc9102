// segway-flood: a hostile participant for fault runs (deploy/soak.sh). Writes garbage to
// segway/command at a given rate for a given time: NaN, 1e9 V, wrong echoes and an unlisted
// controller id. The plant must reject every one of them and the loop go on as it was.
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "dds/participant.h"
#include "garbage_flood.h"
#include "logging/logging.h"
#include "segwayPubSubTypes.h"
#include "service/outcome.h"
#include "service/service.h"
#include "timing/periodic.h"

int main(int argc, char** argv) {
  using namespace segway;
  CLI::App app{"segway-flood: writes garbage commands to segway/command (a fault for soak runs)"};
  service::StandardOptions std_opts;
  service::add_standard_options(app, std_opts);
  double rate = 10000, duration = 3, match_timeout = 10;
  app.add_option("--rate", rate, "samples per second")->check(CLI::Range(1.0, 1e6))->capture_default_str();
  app.add_option("--duration", duration, "how long to flood once a plant matched [s]")
      ->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--match-timeout", match_timeout, "wait this long for a plant to match before giving up [s]")
      ->check(CLI::PositiveNumber)->capture_default_str();
  app.footer("Exit codes: 0 served (the flood ran) or stopped; 1 no_peer (no plant matched) or error; 2 config_error.");
  service::parse_or_exit(app, argc, argv);
  const config::SegwayConfig cfg = service::load_or_exit(
      "segway-flood", std_opts,
      [&](const config::SegwayConfig& c) {
        segway::dds::check_profiles(c.dds.qos_file, c.dds.profile,
                                    {c.dds.address, c.dds.peers, c.dds.discovery_server, c.dds.security_pki,
                                     c.dds.security_identity.empty() ? "flood" : c.dds.security_identity});
      },
      {});
  service::install_signal_handlers();
  int rc = service::kExitOk;
  try {
    logging::EventLog events("flood", std_opts.events_file);
    segway::dds::load_profiles(cfg.dds.qos_file);
    segway::dds::CountingWriterListener listener(segway::dds::kCommandTopic, nullptr);  // outlives the participant
    segway::dds::Participant participant(
        cfg.dds.domain, cfg.dds.profile, "segway-flood",
        segway::dds::Network{cfg.dds.address, cfg.dds.peers, cfg.dds.discovery_server, cfg.dds.security_pki,
                             cfg.dds.security_identity.empty() ? "flood" : cfg.dds.security_identity});
    auto* topic = participant.topic(segway::dds::kCommandTopic,
                                    segway::dds::fdds::TypeSupport(new msg::VoltageCommandPubSubType()));
    // The strongest ownership there is: it would win an exclusive-ownership topic if one were.
    auto* writer = participant.writer(topic, "command.writer", &listener, cfg.loop.deadline_us * 1000LL, 1000000);
    const std::int64_t wait_end = timing::monotonic_ns() + std::llround(match_timeout * 1e9);
    while (listener.counters.matched.load() == 0 && !service::stop_requested() && timing::monotonic_ns() < wait_end)
      timing::sleep_until_ns(timing::monotonic_ns() + 10000000);
    service::RunResult result{service::Outcome::kServed, ""};
    std::uint64_t sent = 0;
    double seconds = 0;
    if (listener.counters.matched.load() == 0) {
      result = service::stop_requested()
                   ? service::RunResult{service::Outcome::kStopped, "asked to stop before a plant matched"}
                   : service::RunResult{service::Outcome::kNoPeer,
                                        "no reader of segway/command matched within " + std::to_string(match_timeout) + " s"};
    } else {
      spdlog::info("segway-flood: {} samples/s on segway/command for {} s", rate, duration);
      events.emit("flood_start", "\"rate\":" + std::to_string(rate));
      const std::int64_t start = timing::monotonic_ns(), end = start + std::llround(duration * 1e9);
      sent = flood::garbage_flood(writer, rate, [&] { return service::stop_requested() || timing::monotonic_ns() >= end; });
      seconds = double(timing::monotonic_ns() - start) * 1e-9;
      events.emit("flood_end", "\"sent\":" + std::to_string(sent));
    }
    participant.delete_writer(writer);
    nlohmann::json j;
    service::write_common_fields(j, "flood", result, config::digest_hex(config::model_digest(cfg)), events.dropped());
    j["sent"] = sent;
    j["seconds"] = seconds;
    j["rate"] = rate;
    spdlog::info("segway-flood: {} garbage commands in {:.2f} s", sent, seconds);
    if (!std_opts.summary_file.empty()) service::write_file(std_opts.summary_file, j.dump(2) + "\n");
    rc = service::exit_code(result.outcome);
  } catch (const segway::dds::SecurityRefused& e) {
    std::fprintf(stderr, "segway-flood: config error: %s\n", e.what());
    rc = service::record_failure("flood", std_opts.summary_file, {service::Outcome::kConfigError, e.what()});
  } catch (const std::exception& e) {
    std::fprintf(stderr, "segway-flood: %s\n", e.what());
    rc = service::record_failure("flood", std_opts.summary_file, {service::Outcome::kError, e.what()});
  }
  logging::shutdown();
  return rc;
}
