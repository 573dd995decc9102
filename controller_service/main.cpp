// segway-controller: the stabilizing controller. Answers every PlantState with a
// VoltageCommand computed by the configured law of common/ (pole placement by default).
#include <cstdio>
#include <cmath>
#include <thread>

#include <spdlog/spdlog.h>

#include "analysis/controllability.h"
#include "control/law_factory.h"
#include "controller_node.h"
#include "dds/participant.h"
#include "service/service.h"
#include "timing/periodic.h"

int main(int argc, char** argv) {
  using namespace segway;
  CLI::App app{"segway-controller: answers each plant state with a voltage command"};
  service::StandardOptions std_opts;
  service::add_standard_options(app, std_opts);
  controller::ControllerOptions o;
  o.process_start_ns = timing::monotonic_ns();
  app.add_option("--controller-id", o.controller_id, "identity written into every command (listed in loop.controllers)")
      ->check(CLI::Range(1u, 4294967295u))
      ->capture_default_str();
  app.add_option("--ownership-strength", o.ownership_strength,
                 "ownership strength of the command writer (for EXCLUSIVE ownership profiles)")
      ->check(CLI::NonNegativeNumber);
  service::parse_or_exit(app, argc, argv);
  const config::SegwayConfig cfg = service::load_or_exit(
      "segway-controller", std_opts, [](const config::SegwayConfig& c) { segway::dds::check_profiles(c.dds.qos_file, c.dds.profile, {c.dds.address, c.dds.peers, c.dds.discovery_server, c.dds.security_pki,
        c.dds.security_identity.empty() ? "controller" : c.dds.security_identity}); },
      {});
  service::install_signal_handlers();
  int rc = service::kExitOk;
  try {
    logging::EventLog events("controller", std_opts.events_file);
    const SegwayModel model(cfg.plant);
    const std::unique_ptr<ControlLaw> law_ptr = make_control_law(model, cfg.controller);
    const ControlLaw& law = *law_ptr;
    spdlog::info("control law: {}", describe_law(model, cfg.controller));
    controller::ControllerNode node(cfg, law, o, events);
    events.emit("ready", "\"since_start_ms\":" + std::to_string(static_cast<double>(timing::monotonic_ns() - o.process_start_ns) * 1e-6));
    spdlog::info("controller {} running on domain {} (profile {})", o.controller_id, cfg.dds.domain, cfg.dds.profile);
    while (!service::stop_requested()) timing::sleep_until_ns(timing::monotonic_ns() + 20000000);
    spdlog::info("controller stopping: {} states, {} commands", node.counters().states.load(),
                 node.counters().commands.load());
    if (!std_opts.summary_file.empty()) service::write_file(std_opts.summary_file, node.summary_json());
  } catch (const std::invalid_argument& e) {
    spdlog::critical("segway-controller: {}", e.what());
    rc = service::kExitUsage;
  } catch (const segway::dds::SecurityRefused& e) {
    spdlog::critical("segway-controller: config error: {}", e.what());
    std::fprintf(stderr, "segway-controller: config error: %s\n", e.what());
    rc = segway::service::kExitUsage;
  } catch (const std::exception& e) {
    spdlog::critical("segway-controller: {}", e.what());
    rc = service::kExitFailure;
  }
  logging::shutdown();
  return rc;
}
