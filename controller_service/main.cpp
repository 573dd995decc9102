// segway-controller: the stabilizing controller. Answers every PlantState with a
// VoltageCommand computed by the configured law of common/ (pole placement by default).
#include <spdlog/spdlog.h>

#include "analysis/controllability.h"
#include "control/excitation.h"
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
  // An identification run (segway-analysis identify): a known voltage on top of the law's.
  std::string excite_kind = "none";
  ExcitationSpec excite_spec;
  app.add_option("--excite", excite_kind,
                 "add a known excitation to the law's voltage for an identification run: chirp (f0 to f1 over "
                 "--excite-sweep, repeated) or prbs; held off while the state is beyond --excite-margin of the "
                 "controllability region")
      ->check(CLI::IsMember({"none", "chirp", "prbs"}))->capture_default_str();
  app.add_option("--excite-amplitude", excite_spec.amplitude, "the excitation's amplitude [V], in (0, u0]");
  app.add_option("--excite-f0", excite_spec.f0, "chirp: first frequency [Hz]")->capture_default_str();
  app.add_option("--excite-f1", excite_spec.f1, "chirp: last frequency [Hz]")->capture_default_str();
  app.add_option("--excite-sweep", excite_spec.sweep_s, "chirp: one sweep from f0 to f1 [s]")->capture_default_str();
  app.add_option("--excite-hold", excite_spec.prbs_hold_s, "prbs: each level held [s]")->capture_default_str();
  app.add_option("--excite-seed", excite_spec.seed, "prbs: its sequence")->capture_default_str();
  app.add_option("--excite-duration", excite_spec.duration_s,
                 "excite this long from the first state [s], then stop (0: throughout)")->capture_default_str();
  app.add_option("--excite-margin", excite_spec.margin,
                 "the excitation is off while the state's margin of the controllability region (1: its edge) is at "
                 "or above this, and back on below 0.8 of it")->capture_default_str();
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
    excite_spec.kind = parse_excitation_kind(excite_kind);
    std::unique_ptr<Excitation> excite;
    if (excite_spec.kind != ExcitationSpec::Kind::kNone) {
      try {
        excite = std::make_unique<Excitation>(excite_spec, cfg.plant.motor.u0, region);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(std::string("--excite: ") + e.what());
      }
      spdlog::info("excitation: {} of {} V{}, off beyond margin {} of the controllability region",
                   excitation_kind_name(excite_spec.kind), excite_spec.amplitude,
                   excite_spec.kind == ExcitationSpec::Kind::kChirp
                       ? fmt::format(" from {} to {} Hz every {} s", excite_spec.f0, excite_spec.f1, excite_spec.sweep_s)
                       : fmt::format(" held {} s", excite_spec.prbs_hold_s),
                   excite_spec.margin);
      if (excite_spec.duration_s > 0) spdlog::info("excitation: for the first {} s of plant time", excite_spec.duration_s);
      o.excite = excite.get();
    }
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
    runtime.ready();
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
