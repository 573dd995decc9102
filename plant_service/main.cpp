// segway-plant: the segway as a DDS plant. Publishes PlantState every control period and
// obeys VoltageCommand and SafetyStatus, driving a PlantBackend chosen by plant.backend:
// the nonlinear model integrated by SUNDIALS CVODE, or a motor board on a serial line.
#include <csignal>
#include <optional>

#include <spdlog/fmt/ranges.h>

#include <spdlog/spdlog.h>

#include "plant_node.h"
#include "service/runtime.h"
#include "serial_backend.h"
#include "simulated_plant.h"

namespace {
/// The simulated plant a SIGUSR1 pushes (scenario push without t=); set before the handler.
segway::plant::SimulatedPlant* g_pushed = nullptr;
}  // namespace

int main(int argc, char** argv) {
  using namespace segway;
  service::Runtime runtime("plant",
                           "segway-plant: the segway behind the DDS plant topics (idl/README.md): the CVODE "
                           "simulation, or a motor board on a serial line (docs/hardware.md)");
  CLI::App& app = runtime.app();
  service::StandardOptions& std_opts = runtime.options();
  plant::PlantOptions o;
  app.add_flag("--lockstep", o.lockstep, "wait for the answer to each state: deterministic, faster than real time");
  runtime.footer("Exit codes: 0 the loop ran to its end (the summary's outcome: stabilized, unsettled or safe_stop) or "
                 "was stopped before it started (stopped); 1 no_peer or error; 2 config_error; 3 backend_fault; 4 fell.");
  app.add_option("--duration", o.duration, "plant time to run [s] (0: until SIGINT/SIGTERM)")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--telemetry", o.telemetry_file, "CSV of every period: t, phi, omega, u, rtt_us, flags");
  app.add_option("--match-timeout-ms", o.match_timeout_ms, "how long to wait for the peers")
      ->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--lockstep-timeout-ms", o.lockstep_timeout_ms, "lockstep: longest wait for one answer")
      ->check(CLI::PositiveNumber)->capture_default_str();
  bool no_wait = false;
  app.add_flag("--no-wait", no_wait, "start the loop without waiting for a controller");
  app.add_flag("--wait-for-supervisor", o.wait_for_supervisor, "also wait for the supervisor before starting");
  app.add_option("--rt-priority", o.rt_priority, "SCHED_FIFO priority of the loop thread (needs CAP_SYS_NICE)")
      ->check(CLI::Range(0, 99))->capture_default_str();
  app.add_option("--cpu", o.cpu, "pin the loop thread to this CPU")->check(CLI::Range(0, 1023));
  std::string backend_name, device;
  app.add_option("--backend", backend_name, "what to drive: simulated (CVODE) or serial (a motor board); overrides plant.backend")
      ->check(CLI::IsMember({"simulated", "serial"}));
  app.add_option("--device", device, "the motor board's tty; overrides plant.serial.device");
  std::vector<std::string> plant_sets;
  app.add_option("--plant-set", plant_sets,
                 "simulated plant only: override a plant.* key of the model it integrates (key.path=value, "
                 "repeatable), e.g. plant.link2.mass=80: a plant that differs from the model every service, this "
                 "one's announced digest included, keeps from the config");
  std::string scenario_text;
  app.add_option("--scenario", scenario_text,
                 "simulated plant only, items joined by ';': rider:t=T,m2=KG makes the upper link (the rider) KG "
                 "from plant time T s on; push:t=T,torque=NM,ms=MS[,link=1|2] pushes the upper (or lower) link with "
                 "NM N*m for MS ms from T s (up to 16); push:torque=NM,ms=MS[,link=1|2] (no t=) pushes each time "
                 "the plant receives SIGUSR1");
  // The model the simulated plant integrates: the config's, or with --plant-set on top.
  std::optional<SegwayParams> truth;
  plant::PlantScenario scenario;
  runtime.check([&](const config::SegwayConfig& c) {
    // Parsed by now: --backend and --device are overrides of the config's keys.
    if ((!plant_sets.empty() || !scenario_text.empty()) && c.plant_io.backend != "simulated")
      throw std::invalid_argument("--plant-set and --scenario change the simulated plant; plant.backend is " +
                                  c.plant_io.backend + " (a board has the physics it has)");
    if (!plant_sets.empty()) {
      truth = config::load_plant_overrides(service::find_config(std_opts.config), std_opts.sets, plant_sets);
      (void)SegwayModel(*truth);  // refused here, naming the parameter, rather than in the loop
    }
    scenario = plant::parse_scenario(scenario_text);
    if (scenario.rider) (void)SegwayModel(plant::after_rider_step(truth.value_or(c.plant), *scenario.rider));
    if (o.lockstep && c.plant_io.backend != "simulated")
      throw std::invalid_argument("--lockstep needs plant.backend simulated (a " + c.plant_io.backend +
                                  " plant runs in real time)");
  });
  runtime.output("--telemetry", o.telemetry_file);
  // --backend and --device become --set overrides once parsed: before the config is loaded.
  app.parse_complete_callback([&] {
    if (!backend_name.empty()) std_opts.sets.push_back("plant.backend=" + backend_name);
    if (!device.empty()) std_opts.sets.push_back("plant.serial.device=" + device);
    o.wait_for_controller = !no_wait;
  });
  return runtime.run(argc, argv, [&](const config::SegwayConfig& cfg, logging::EventLog& events) {
    const SegwayModel model(truth.value_or(cfg.plant));
    if (truth)
      spdlog::warn("the simulated plant integrates a model that differs from the config's (--plant-set {}): m2 = {} kg, "
                   "c0 = {} N*m/rad; the services keep the config's",
                   fmt::join(plant_sets, " "), truth->m2, truth->c0);
    if (scenario.rider)
      spdlog::info("scenario: the rider becomes {} kg at t = {} s", scenario.rider->m2, scenario.rider->t);
    for (const plant::Push& p : scenario.pushes)
      spdlog::info("scenario: a push of {} N*m on link {} for {} ms at t = {} s", p.torque, p.link, p.duration * 1e3, p.t);
    if (scenario.signal_push)
      spdlog::info("scenario: a push of {} N*m on link {} for {} ms on each SIGUSR1", scenario.signal_push->torque,
                   scenario.signal_push->link, scenario.signal_push->duration * 1e3);
    std::unique_ptr<plant::PlantBackend> backend;
    if (cfg.plant_io.backend == "serial") {
      backend = std::make_unique<plant::SerialBackend>(cfg.plant_io.serial);
    } else {
      auto simulated = std::make_unique<plant::SimulatedPlant>(model, cfg.simulation, scenario);
      if (scenario.signal_push) {
        g_pushed = simulated.get();
        struct sigaction sa {};
        sa.sa_handler = [](int) { g_pushed->request_push(); };
        sigemptyset(&sa.sa_mask);
        sa.sa_flags = SA_RESTART;
        sigaction(SIGUSR1, &sa, nullptr);
      }
      backend = std::move(simulated);
    }
    runtime.ready();
    plant::PlantNode node(cfg, *backend, o, events);
    const int rc = node.run();
    if (scenario.signal_push) std::signal(SIGUSR1, SIG_IGN);  // the backend goes before the handler would
    return service::Ran{rc, node.summary_json()};
  });
}
