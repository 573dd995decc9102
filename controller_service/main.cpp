// segway-controller: the stabilizing controller. Answers every PlantState with a
// VoltageCommand computed by the configured law of common/ (pole placement by default).
#include <cmath>
#include <thread>

#include <spdlog/spdlog.h>

#include "analysis/controllability.h"
#include "control/make_controller.h"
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
  app.add_option("--controller-id", o.controller_id, "identity written into every command")->capture_default_str();
  app.add_option("--ownership-strength", o.ownership_strength,
                 "ownership strength of the command writer (for EXCLUSIVE ownership profiles)")
      ->check(CLI::NonNegativeNumber);
  service::parse_or_exit(app, argc, argv);
  const config::SegwayConfig cfg = service::load_or_exit(
      "segway-controller", std_opts, [](const config::SegwayConfig& c) { segway::dds::check_profiles(c.dds.qos_file, c.dds.profile); },
      {});
  service::install_signal_handlers();
  int rc = service::kExitOk;
  try {
    logging::EventLog events("controller", std_opts.events_file);
    const SegwayModel model(cfg.plant);
    const LinearStateFeedback law =
        make_pole_placement(model, cfg.controller.pole_placement.lambda0, cfg.controller.pole_placement.poles, cfg.controller.saturate);
    {
      const Eigen::Matrix<double, 1, 6>& K = law.gain();
      spdlog::info("pole placement ({}): K = [{:.5g} {:.5g} {:.5g} {:.5g} {:.5g} {:.5g}], {}saturated",
                   cfg.controller.pole_placement.poles.empty() ? "all poles at -" + std::to_string(cfg.controller.pole_placement.lambda0)
                                                : std::string("explicit poles"),
                   K[0], K[1], K[2], K[3], K[4], K[5], cfg.controller.saturate ? "" : "not ");
    }
    controller::ControllerNode node(cfg, law, o, events);
    spdlog::info("controller {} running on domain {} (profile {})", o.controller_id, cfg.dds.domain, cfg.dds.profile);
    while (!service::stop_requested()) timing::sleep_until_ns(timing::monotonic_ns() + 20000000);
    spdlog::info("controller stopping: {} states, {} commands", node.counters().states.load(),
                 node.counters().commands.load());
    if (!std_opts.summary_file.empty()) service::write_file(std_opts.summary_file, node.summary_json());
  } catch (const std::invalid_argument& e) {
    spdlog::critical("segway-controller: {}", e.what());
    rc = service::kExitUsage;
  } catch (const std::exception& e) {
    spdlog::critical("segway-controller: {}", e.what());
    rc = service::kExitFailure;
  }
  logging::shutdown();
  return rc;
}
