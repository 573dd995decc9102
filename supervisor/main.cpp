// segway-supervisor: the safety monitor. Watches state and command topics, computes the
// controllability margin |e·q| / (u0|β|/λ1) of every state, publishes SafetyStatus.
// SIGUSR1 is the operator's reset of a latched SAFE_STOP.
#include <spdlog/spdlog.h>

#include "analysis/controllability.h"
#include "service/runtime.h"
#include "supervisor_node.h"

int main(int argc, char** argv) {
  using namespace segway;
  service::Runtime runtime("supervisor",
                           "segway-supervisor: safety monitor of the segway loop (SIGUSR1 resets a latched SAFE_STOP)");
  runtime.footer("Exit codes: 0 when asked to stop (SIGINT/SIGTERM), whatever it saw: the summary's outcome says what "
                 "(served, safe_stop, no_peer); 1 error; 2 config_error.");
  return runtime.run(argc, argv, [&runtime](const config::SegwayConfig& cfg, logging::EventLog& events) {
    const auto analysis = analyze_controllability(SegwayModel(cfg.plant));
    if (analysis.strip)
      spdlog::info("controllability strip: lambda1 = {:.4f} 1/s, bound {:.4f}, limit angle {:.3f} deg",
                   analysis.strip->lambda1, analysis.strip->bound, analysis.strip->limit_angle * kDegPerRad);
    else if (analysis.region)
      spdlog::info("two unstable modes ({:.4f} and {:.4f} 1/s): the margin is the gauge of the null-controllable region, "
                   "limit angle {:.3f} deg",
                   analysis.region->unstable_eigenvalues[0].real(), analysis.region->unstable_eigenvalues[1].real(),
                   analysis.region->limit_angle * kDegPerRad);
    else
      spdlog::warn("no null-controllable region ({}): the margin is not monitored", analysis.region_reason);
    runtime.ready();
    supervisor::SupervisorNode node(cfg, analysis.region, events);
    node.run();
    return service::Ran{service::kExitOk, node.summary_json()};
  });
}
