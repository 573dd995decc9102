// segway-drive: the setpoint writer (a rider's throttle, an operator). Publishes
// segway/setpoint at its own period: a constant speed, a speed profile over time, or a position.
// The controller moves its reference motion toward it within the speed envelope; when this
// process stops (or its setpoints stop arriving), the controller brings the segway to a
// controlled stop.
#include <cmath>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "drive_profile.h"
#include "logging/logging.h"
#include "segway.h"
#include "service/runtime.h"
#include "timing/periodic.h"

int main(int argc, char** argv) {
  using namespace segway;
  service::Runtime runtime(
      "drive", "segway-drive: writes the drive setpoint (segway/setpoint): a speed, a speed profile or a position",
      "operator");
  CLI::App& app = runtime.app();
  double speed = NAN, position = NAN, duration = NAN, hold = 1.0, match_timeout = 10.0;
  int period_ms = 20;
  std::string profile_spec;
  auto* o_speed = app.add_option("--speed", speed, "hold this forward speed of the wheel centre [m/s]");
  auto* o_profile = app.add_option("--profile", profile_spec,
                                   "speed against time \"t:v,t:v,...\" [s:m/s], linear in between, e.g. "
                                   "\"0:0,2:1.0,8:1.0,10:0\"");
  auto* o_position = app.add_option("--position", position, "go to this position of the wheel centre and stop [m]");
  o_speed->excludes(o_profile)->excludes(o_position);
  o_profile->excludes(o_position);
  app.add_option("--duration", duration, "--speed/--position: how long to write [s] (default: until SIGINT/SIGTERM)")
      ->check(CLI::PositiveNumber);
  app.add_option("--hold", hold, "--profile: keep writing its last speed this long after its end [s]")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--period-ms", period_ms, "setpoint period [ms]; below controller.drive.setpoint_timeout_ms")
      ->check(CLI::Range(1, 1000))->capture_default_str();
  app.add_option("--match-timeout", match_timeout, "wait this long for a controller before giving up [s]; the "
                                                   "profile's clock starts when one is matched")
      ->check(CLI::PositiveNumber)->capture_default_str();
  runtime.footer("Exactly one of --speed, --profile, --position. Under DDS Security it runs as the 'operator' identity, "
                 "the only one the permissions let write segway/setpoint. Exit codes: 0 served or stopped; 1 no_peer "
                 "(no controller matched) or error; 2 config_error.");
  std::unique_ptr<drive::SpeedProfile> profile;
  runtime.check([&](const config::SegwayConfig& c) {
    if (int(!std::isnan(speed)) + int(!profile_spec.empty()) + int(!std::isnan(position)) != 1)
      throw std::invalid_argument("give exactly one of --speed, --profile, --position");
    if (!profile_spec.empty()) profile = std::make_unique<drive::SpeedProfile>(profile_spec);
    if (!std::isnan(speed) && !std::isfinite(speed)) throw std::invalid_argument("--speed must be finite");
    if (!std::isnan(position) && !std::isfinite(position)) throw std::invalid_argument("--position must be finite");
    if (period_ms >= c.controller.drive.setpoint_timeout_ms)
      throw std::invalid_argument("--period-ms " + std::to_string(period_ms) +
                                  " is not below controller.drive.setpoint_timeout_ms (" +
                                  std::to_string(c.controller.drive.setpoint_timeout_ms) + ")");
  });
  return runtime.run(argc, argv, [&](const config::SegwayConfig& cfg, logging::EventLog& events) {
    segway::dds::CountingWriterListener listener(segway::dds::kSetpointTopic, &events);
    service::LoopEndpoints endpoints(cfg, runtime.process(), runtime.identity());
    auto* writer = endpoints.setpoint_writer(&listener);
    const char* mode = profile ? "profile" : !std::isnan(speed) ? "speed" : "position";
    spdlog::info("segway-drive: {} on domain {}, every {} ms; waiting for a controller", mode, cfg.dds.domain, period_ms);
    const std::int64_t wait_end = timing::monotonic_ns() + std::llround(match_timeout * 1e9);
    while (listener.counters.matched.load() == 0 && !service::stop_requested() && timing::monotonic_ns() < wait_end)
      timing::sleep_until_ns(timing::monotonic_ns() + 10000000);
    service::RunResult result{service::Outcome::kServed, ""};
    std::uint64_t written = 0;
    double last_speed = 0;
    const std::int64_t start = timing::monotonic_ns();
    double elapsed = 0;
    if (listener.counters.matched.load() == 0) {
      result = service::stop_requested()
                   ? service::RunResult{service::Outcome::kStopped, "asked to stop before a controller matched"}
                   : service::RunResult{service::Outcome::kNoPeer, "no controller matched segway/setpoint within " +
                                                                      std::to_string(match_timeout) + " s"};
    } else {
      events.emit("drive_start", std::string(R"("mode":")") + mode + "\"");
      const double end = profile ? profile->duration() + hold : std::isnan(duration) ? INFINITY : duration;
      msg::DriveSetpoint s{};
      s.drive_epoch(service::random_epoch());
      const std::int64_t period_ns = period_ms * 1000000LL;
      std::int64_t next = start;
      while (!service::stop_requested()) {
        elapsed = double(timing::monotonic_ns() - start) * 1e-9;
        if (elapsed > end) break;
        if (std::isnan(position)) {
          s.mode(msg::DRIVE_SPEED);
          last_speed = profile ? profile->speed(elapsed) : speed;
          s.speed(last_speed);
        } else {
          s.mode(msg::DRIVE_POSITION);
          s.position(position);
        }
        s.seq(written);
        s.stamp_ns(timing::monotonic_ns());
        if (writer->write(&s)) ++written;
        next += period_ns;
        timing::sleep_until_ns(next);
      }
      events.emit("drive_end", "\"setpoints\":" + std::to_string(written));
    }
    nlohmann::json j;
    service::write_common_fields(j, "drive", result, config::digest_hex(config::model_digest(cfg)), events.dropped());
    j["mode"] = mode;
    j["setpoints_written"] = written;
    j["period_ms"] = period_ms;
    j["seconds"] = elapsed;
    if (profile) {
      j["profile"] = profile_spec;
      j["profile_distance"] = profile->distance(profile->duration());
    } else if (!std::isnan(speed)) {
      j["speed"] = speed;
    } else {
      j["position"] = position;
    }
    j["last_speed"] = last_speed;
    j["deadline_misses"] = listener.counters.deadline_missed.load();
    spdlog::info("segway-drive: {} setpoints in {:.2f} s", written, elapsed);
    return service::Ran{service::exit_code(result.outcome), j.dump(2) + "\n"};
  });
}
