// segway-controller: the stabilizing controller. Answers every PlantState with a
// VoltageCommand computed by the configured law of common/ (pole placement by default).
#include <cmath>
#include <thread>

#include <spdlog/spdlog.h>

#include "analysis/controllability.h"
#include "control/law_factory.h"
#include "controller_node.h"
#include "service/runtime.h"
#include "timing/periodic.h"

int main(int argc, char** argv) {
  using namespace segway;
  service::Runtime runtime("controller", "segway-controller: answers each plant state with a voltage command");
  runtime.footer("Exit codes: 0 when asked to stop (SIGINT/SIGTERM), whatever it saw: the summary's outcome says what "
                 "(served, safe_stop, no_peer); 1 error; 2 config_error.");
  CLI::App& app = runtime.app();
  controller::ControllerOptions o;
  o.process_start_ns = timing::monotonic_ns();
  app.add_option("--controller-id", o.controller_id, "identity written into every command (listed in loop.controllers)")
      ->check(CLI::Range(1u, 4294967295u))
      ->capture_default_str();
  app.add_option("--ownership-strength", o.ownership_strength,
                 "ownership strength of the command writer (for EXCLUSIVE ownership profiles)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--rt-priority", o.rt_priority,
                 "SCHED_FIFO priority of the thread that runs the law, with locked memory: the controller's own "
                 "(controller.dispatch waitset) or the Fast DDS thread that delivers the states (listener), "
                 "adopted when it first runs the law; needs CAP_SYS_NICE")
      ->check(CLI::Range(0, 99))->capture_default_str();
  app.add_option("--cpu", o.cpu, "pin the thread that runs the law to this CPU (either dispatch)")
      ->check(CLI::Range(0, 1023));
  return runtime.run(argc, argv, [&](const config::SegwayConfig& cfg, logging::EventLog& events) {
    const SegwayModel model(cfg.plant);
    // Driving: the law built unsaturated answers the deviation from the reference motion; the
    // bias and the bound are the node's (control/drive.h). At rest it is the law as configured.
    ControllerSpec unsaturated = cfg.controller;
    unsaturated.saturate = false;
    const std::unique_ptr<ControlLaw> law_ptr = make_control_law(model, unsaturated);
    const ControlLaw& law = *law_ptr;
    spdlog::info("control law: {}", describe_law(model, cfg.controller));
    const auto region = analyze_controllability(model).region;
    controller::DriveInput drive(cfg.plant, cfg.controller.drive,
                     region ? drive_speed_limit(*region, cfg.plant, cfg.controller.drive) : 0.0);
    if (drive.speed_limit() == 0)
      spdlog::warn("drive: the region at rest is narrower than controller.drive.min_limit_angle_deg ({} deg): this "
                   "segway may stand but not drive (every setpoint is clipped to 0)",
                   cfg.controller.drive.min_limit_angle_deg);
    spdlog::info("drive: speed limit {:.3f} m/s (no steady motion beyond {:.3f} m/s), acceleration {} m/s^2, "
                 "setpoint timeout {} ms",
                 drive.speed_limit(), max_steady_speed(cfg.plant), cfg.controller.drive.max_accel,
                 cfg.controller.drive.setpoint_timeout_ms);
    o.drive = &drive;
    o.u0 = cfg.plant.motor.u0;
    o.saturate = cfg.controller.saturate;
    // The rider online: built here, off the control path (every law of the schedule).
    std::unique_ptr<RiderOnline> rider;
    if (cfg.controller.rider.online) {
      rider = std::make_unique<RiderOnline>(cfg.plant, cfg.controller);
      spdlog::info("rider online: m2 estimated from {} kg, the law scheduled over {}-{} kg every {} kg",
                   cfg.plant.m2, cfg.controller.rider.m2_min, cfg.controller.rider.m2_max, cfg.controller.rider.grid_kg);
      o.rider = rider.get();
    }
    o.dispatch = controller::parse_dispatch(cfg.controller_service.dispatch);
    o.spin_ns = cfg.controller_service.spin_us * 1000LL;
    o.period_ns = cfg.loop.period_us * 1000LL;
    const service::CpuLatencyHold pm_qos(cfg.loop.cpu_dma_latency_us);
    controller::ControllerNode node(cfg, law, o, events);
    const std::string setup_failures = node.thread_setup_failures();
    if (!setup_failures.empty()) spdlog::warn("control thread: {}", setup_failures);
    events.emit("ready", "\"since_start_ms\":" + std::to_string(static_cast<double>(timing::monotonic_ns() - o.process_start_ns) * 1e-6));
    spdlog::info("controller {} running on domain {} (profile {}), the law on {}", o.controller_id, cfg.dds.domain,
                 cfg.dds.profile, o.dispatch == controller::Dispatch::kWaitSet ? "its own thread (WaitSet)" : "the Fast DDS listener");
    bool warned = false;
    while (!service::stop_requested()) {
      timing::sleep_until_ns(timing::monotonic_ns() + 20000000);
      // In listener mode the thread that runs the law is set up when the first state comes.
      if (!warned && o.dispatch == controller::Dispatch::kListener && node.counters().control_thread_tid.load() != 0) {
        warned = true;
        if (const std::string f = node.thread_setup_failures(); f != setup_failures)
          spdlog::warn("control thread (Fast DDS's, adopted): {}", f);
      }
    }
    spdlog::info("controller stopping: {} states, {} commands", node.counters().states.load(),
                 node.counters().commands.load());
    return service::Ran{service::kExitOk, node.summary_json()};
  });
}
