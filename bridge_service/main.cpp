// segway-bridge: the loop as the field's tools see it. Reads the loop's topics as an ordinary
// participant (it writes none), serves them live over the Foxglove WebSocket protocol with a
// self-contained live page on the same port, and records them into MCAP. Off the real-time
// path: it runs at normal priority, and a slow bridge or client loses only its own frames.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <memory>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "bridge_node.h"
#include "recorder.h"
#include "service/runtime.h"
#include "timing/periodic.h"
#include "ws_server.h"

namespace segway::embedded {
extern const char kLivePage[];
}

namespace {

using namespace segway;

std::string fmt_double(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

/// serverInfo's metadata: what a viewer needs to draw the machine to scale and to judge it.
std::map<std::string, std::string> metadata_of(const config::SegwayConfig& cfg) {
  const SegwayParams& p = cfg.plant;
  return {{"wheel_radius_m", fmt_double(p.R)},
          {"link1_length_m", fmt_double(p.l)},
          {"link2_centre_m", fmt_double(p.r2)},
          {"link1_mass_kg", fmt_double(p.m1)},
          {"link2_mass_kg", fmt_double(p.m2)},
          {"spring_c0", fmt_double(p.c0)},
          {"spring_b0", fmt_double(p.b0)},
          {"u0_v", fmt_double(p.motor.u0)},
          {"period_us", std::to_string(cfg.loop.period_us)},
          {"domain", std::to_string(cfg.dds.domain)},
          {"config_digest", config::digest_hex(config::model_digest(cfg))},
          {"naming", cfg.dds.ros2_naming ? "ros2" : "segway"}};
}

/// --record with strftime's % fields (e.g. run-%Y%m%d-%H%M%S.mcap) named by this start's local
/// time, so that a restarted service does not overwrite its last recording.
std::string expand_time(const std::string& pattern) {
  if (pattern.find('%') == std::string::npos) return pattern;
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  char out[4096];
  const std::size_t n = std::strftime(out, sizeof out, pattern.c_str(), &local);
  if (n == 0) throw std::invalid_argument("--record " + pattern + ": cannot expand its % fields");
  return std::string(out, n);
}

}  // namespace

int main(int argc, char** argv) {
  service::Runtime runtime("bridge",
                           "segway-bridge: the loop live in a browser, Foxglove or Lichtblick (Foxglove WebSocket "
                           "protocol and a live page on one port) and recorded into MCAP",
                           "observer");
  CLI::App& app = runtime.app();
  std::string bind = "127.0.0.1", record;
  int port = 8765;
  bool no_live = false;
  double duration = NAN;
  bridge::ServerOptions server_options;
  app.add_option("--bind", bind,
                 "serve the page and the WebSocket on this IPv4 address (another than 127.0.0.1, e.g. 0.0.0.0, lets "
                 "other machines connect: an explicit choice; --address is the DDS host address, as for every service)")
      ->capture_default_str();
  app.add_option("--port", port, "TCP port of the page and the WebSocket (0: any free port)")
      ->check(CLI::Range(0, 65535))->capture_default_str();
  app.add_flag("--no-live", no_live, "record only: serve nothing");
  app.add_option("--record", record,
                 "record every topic into this MCAP file (zstd chunks, indexed); strftime fields (%Y%m%d-%H%M%S) "
                 "name it by the start time");
  app.add_option("--duration", duration, "stop after this long [s] (default: at SIGINT/SIGTERM)")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-clients", server_options.max_clients, "WebSocket clients at once; more are answered 503")
      ->check(CLI::Range(1, 4096))->capture_default_str();
  app.add_option("--client-queue", server_options.client_queue_frames,
                 "frames queued per client; a client that reads slower loses its newest frames (counted)")
      ->check(CLI::Range(16, 1 << 20))->capture_default_str();
  std::string record_file;  // --record with its time fields expanded
  runtime.footer("Topics read: segway/state, segway/command, segway/safety, segway/setpoint (rt/... with "
                 "dds.ros2_naming); it writes none. Under DDS Security it runs as the read-only 'observer' identity. "
                 "Open http://BIND:PORT/ in a browser, or ws://BIND:PORT in Foxglove / Lichtblick (subprotocol "
                 "foxglove.websocket.v1 or foxglove.sdk.v1). Exit codes: 0 served or stopped; 1 no_peer (no state "
                 "received) or error; 2 config_error (also: the port cannot be bound, the record file cannot be "
                 "written).");
  runtime.check([&](const config::SegwayConfig&) {
    if (no_live && record.empty()) throw std::invalid_argument("--no-live without --record would do nothing");
    record_file = expand_time(record);
    if (!record_file.empty()) {
      std::FILE* f = std::fopen(record_file.c_str(), "ab");
      if (!f) throw std::invalid_argument("--record " + record_file + ": cannot be written: " + std::strerror(errno));
      std::fclose(f);
    }
    bridge::check_bind_address(bind);
  });
  return runtime.run(argc, argv, [&](const config::SegwayConfig& cfg, logging::EventLog& events) {
    const std::vector<observe::ChannelInfo> channels = bridge::loop_channels(cfg);
    std::unique_ptr<bridge::Server> server;
    std::vector<bridge::SampleSink*> sinks;
    if (!no_live) {
      server_options.address = bind;
      server_options.port = static_cast<std::uint16_t>(port);
      server_options.metadata = metadata_of(cfg);
      server = std::make_unique<bridge::Server>(server_options, channels, embedded::kLivePage);
      try {
        server->start();
      } catch (const std::runtime_error& e) {
        throw std::invalid_argument(e.what());  // a port taken or an address not ours: the operator's to fix
      }
      sinks.push_back(server.get());
      spdlog::info("segway-bridge: live on http://{}:{}/ (Foxglove: ws://{}:{})", bind, server->port(), bind,
                   server->port());
      events.emit("serving", "\"address\":\"" + bind + "\",\"port\":" + std::to_string(server->port()));
    }
    std::unique_ptr<bridge::Recorder> recorder;
    if (!record_file.empty()) {
      recorder = std::make_unique<bridge::Recorder>(record_file, channels);
      sinks.push_back(recorder.get());
      spdlog::info("segway-bridge: recording into {}", record_file);
    }
    bridge::BridgeNode node(cfg, runtime.process(), runtime.identity(), sinks, events);
    const std::int64_t start = timing::monotonic_ns();
    const std::int64_t end = std::isnan(duration) ? INT64_MAX : start + std::llround(duration * 1e9);
    std::int64_t next_report = start + 5'000'000'000LL;
    while (!service::stop_requested() && timing::monotonic_ns() < end) {
      timing::sleep_until_ns(std::min(end, timing::monotonic_ns() + 50'000'000));
      if (timing::monotonic_ns() >= next_report) {
        next_report += 5'000'000'000LL;
        spdlog::info("segway-bridge: {} states, {} commands; {} clients, {} frames sent, {} dropped{}",
                     node.received(bridge::kStateChannel), node.received(bridge::kCommandChannel),
                     server ? server->counters().clients_now.load() : 0,
                     server ? server->counters().frames_sent.load() : 0,
                     server ? server->counters().frames_dropped.load() : 0,
                     recorder ? fmt::format("; {} recorded", recorder->recorded()) : std::string());
      }
    }
    // What the loop sent before it stopped may still be on its way (in the socket's buffer, on
    // a starved receive thread): take it while it keeps coming, for up to 3 s.
    for (int i = 0; i < 30; ++i) {
      const std::uint64_t before = node.received(bridge::kStateChannel) + node.received(bridge::kCommandChannel);
      timing::sleep_until_ns(timing::monotonic_ns() + 100'000'000);
      if (node.received(bridge::kStateChannel) + node.received(bridge::kCommandChannel) == before) break;
    }
    node.stop();
    if (server) server->stop();
    if (recorder) recorder->close();
    const double seconds = double(timing::monotonic_ns() - start) * 1e-9;

    service::RunResult result{service::Outcome::kServed, ""};
    if (node.received(bridge::kStateChannel) == 0)
      result = {service::Outcome::kNoPeer, "no state received on " + channels[0].topic};
    if (recorder && !recorder->error().empty()) result = {service::Outcome::kError, "recording: " + recorder->error()};
    nlohmann::json j;
    service::write_common_fields(j, "bridge", result, config::digest_hex(config::model_digest(cfg)), events.dropped());
    j["seconds"] = seconds;
    node.write_summary(j);
    if (server) {
      const bridge::ServerCounters& c = server->counters();
      j["live"] = {{"address", bind},
                   {"port", server->port()},
                   {"connections", c.connections.load()},
                   {"connections_refused", c.connections_refused.load()},
                   {"clients", c.clients.load()},
                   {"clients_refused", c.clients_refused.load()},
                   {"pages_served", c.pages_served.load()},
                   {"http_refused", c.http_refused.load()},
                   {"bad_requests", c.bad_requests.load()},
                   {"frames_sent", c.frames_sent.load()},
                   {"bytes_sent", c.bytes_sent.load()},
                   {"frames_dropped", c.frames_dropped.load()},
                   {"inbox_dropped", c.inbox_dropped.load()},
                   {"subscriptions", c.subscriptions.load()},
                   {"unsubscriptions", c.unsubscriptions.load()},
                   {"refused",
                    {{"malformed", c.malformed.load()},
                     {"unknown_op", c.unknown_ops.load()},
                     {"unsupported_op", c.unsupported_ops.load()},
                     {"unknown_channel", c.unknown_channels.load()},
                     {"binary", c.binary_refused.load()},
                     {"oversized", c.oversized.load()}}}};
    }
    if (recorder)
      j["record"] = {{"file", recorder->path()},
                     {"messages", recorder->recorded()},
                     {"dropped", recorder->dropped()},
                     {"bytes", recorder->bytes()},
                     {"error", recorder->error()}};
    spdlog::info("segway-bridge: {} states in {:.1f} s", node.received(bridge::kStateChannel), seconds);
    return service::Ran{service::exit_code(result.outcome), j.dump(2) + "\n"};
  });
}
