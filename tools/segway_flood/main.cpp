// segway-flood: a hostile participant for fault runs (tools/dev/soak.sh). Writes garbage to
// segway/command at a given rate for a given time: NaN, 1e9 V, wrong echoes and an unlisted
// controller id. The plant must reject every one of them and the loop go on as it was.
#include <cmath>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "dds/participant.h"
#include "garbage_flood.h"
#include "logging/logging.h"
#include "service/runtime.h"
#include "timing/periodic.h"

int main(int argc, char** argv) {
  using namespace segway;
  service::Runtime runtime("flood", "segway-flood: writes garbage commands to segway/command (a fault for soak runs)");
  CLI::App& app = runtime.app();
  double rate = 10000, duration = 3, match_timeout = 10;
  app.add_option("--rate", rate, "samples per second")->check(CLI::Range(1.0, 1e6))->capture_default_str();
  app.add_option("--duration", duration, "how long to flood once a plant matched [s]")
      ->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--match-timeout", match_timeout, "wait this long for a plant to match before giving up [s]")
      ->check(CLI::PositiveNumber)->capture_default_str();
  runtime.footer("Exit codes: 0 served (the flood ran) or stopped; 1 no_peer (no plant matched) or error; 2 config_error.");
  return runtime.run(argc, argv, [&](const config::SegwayConfig& cfg, logging::EventLog& events) {
    segway::dds::CountingWriterListener listener(segway::dds::kCommandTopic, nullptr);  // outlives the participant
    service::LoopEndpoints endpoints(cfg, runtime.process(), runtime.identity());
    // The strongest ownership there is: it would win an exclusive-ownership topic if one were.
    auto* writer = endpoints.command_writer(&listener, 1000000);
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
    endpoints.participant().delete_writer(writer);
    nlohmann::json j;
    service::write_common_fields(j, "flood", result, config::digest_hex(config::model_digest(cfg)), events.dropped());
    j["sent"] = sent;
    j["seconds"] = seconds;
    j["rate"] = rate;
    spdlog::info("segway-flood: {} garbage commands in {:.2f} s", sent, seconds);
    return service::Ran{service::exit_code(result.outcome), j.dump(2) + "\n"};
  });
}
