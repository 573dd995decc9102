// segway-supervisor: the safety monitor. Watches state and command topics, computes the
// controllability margin |e·q| / (u0|β|/λ1) of every state, publishes SafetyStatus.
// SIGUSR1 is the operator's reset of a latched SAFE_STOP.
#include <cstdio>
#include <spdlog/spdlog.h>

#include "analysis/controllability.h"
#include "dds/participant.h"
#include "service/outcome.h"
#include "service/service.h"
#include "supervisor_node.h"

int main(int argc, char** argv) {
  using namespace segway;
  CLI::App app{"segway-supervisor: safety monitor of the segway loop (SIGUSR1 resets a latched SAFE_STOP)"};
  service::StandardOptions std_opts;
  service::add_standard_options(app, std_opts);
  app.footer("Exit codes: 0 when asked to stop (SIGINT/SIGTERM), whatever it saw: the summary's outcome says what "
             "(served, safe_stop, no_peer); 1 error; 2 config_error.");
  service::parse_or_exit(app, argc, argv);
  const config::SegwayConfig cfg = service::load_or_exit(
      "segway-supervisor", std_opts, [](const config::SegwayConfig& c) { segway::dds::check_profiles(c.dds.qos_file, c.dds.profile, {c.dds.address, c.dds.peers, c.dds.discovery_server, c.dds.security_pki,
        c.dds.security_identity.empty() ? "supervisor" : c.dds.security_identity}); },
      {});
  service::install_signal_handlers();
  int rc = service::kExitOk;
  // A run that stops on an exception still leaves a summary that says so.
  auto failed = [&](service::Outcome outcome, const std::string& why) {
    rc = service::record_failure("supervisor", std_opts.summary_file, {outcome, why});
  };
  try {
    logging::EventLog events("supervisor", std_opts.events_file);
    const auto analysis = analyze_controllability(SegwayModel(cfg.plant));
    if (analysis.strip)
      spdlog::info("controllability strip: lambda1 = {:.4f} 1/s, bound {:.4f}, limit angle {:.3f} deg",
                   analysis.strip->lambda1, analysis.strip->bound, analysis.strip->limit_angle * 180 / M_PI);
    else if (analysis.region)
      spdlog::info("two unstable modes ({:.4f} and {:.4f} 1/s): the margin is the gauge of the null-controllable region, "
                   "limit angle {:.3f} deg",
                   analysis.region->unstable_eigenvalues[0].real(), analysis.region->unstable_eigenvalues[1].real(),
                   analysis.region->limit_angle * 180 / M_PI);
    else
      spdlog::warn("no null-controllable region ({}): the margin is not monitored", analysis.region_reason);
    supervisor::SupervisorNode node(cfg, analysis.region, events);
    node.run();
    if (!std_opts.summary_file.empty()) service::write_file(std_opts.summary_file, node.summary_json());
    spdlog::info("supervisor done");
  } catch (const segway::dds::SecurityRefused& e) {
    spdlog::critical("segway-supervisor: config error: {}", e.what());
    std::fprintf(stderr, "segway-supervisor: config error: %s\n", e.what());
    failed(service::Outcome::kConfigError, e.what());
  } catch (const std::exception& e) {
    spdlog::critical("segway-supervisor: {}", e.what());
    failed(service::Outcome::kError, e.what());
  }
  logging::shutdown();
  return rc;
}
