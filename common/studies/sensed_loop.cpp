#include "studies/sensed_loop.h"

#include <cmath>
#include <stdexcept>

namespace segway::hw {

SensedLoopResult run_sensed_loop(Simulator& sim, const ControlLaw& law, const SuccessSet& success, BoardModel& board,
                                 const Vector6& x0, const SensedLoopOptions& o) {
  if (o.period_us == 0) throw std::invalid_argument("period_us: must be > 0");
  SensorBridge bridge(board.info(o.period_us), o.bridge);
  const double u0 = sim.model().params().motor.u0;
  const double dt = o.period_us * 1e-6;
  const long steps = static_cast<long>(std::ceil(o.horizon / dt));
  SensedLoopResult r;
  sim.reset(0.0, x0);
  board.actuate(0, false);
  std::uint32_t t_us = 0;
  for (long k = 0;; ++k) {
    const Vector6& x = sim.state();
    r.max_abs_phi1 = std::max(r.max_abs_phi1, std::abs(x[kPhi1]));
    r.max_abs_phi2 = std::max(r.max_abs_phi2, std::abs(x[kPhi2]));
    r.time = sim.time();
    if (std::abs(x[kPhi1]) > o.fall_angle || std::abs(x[kPhi2]) > o.fall_angle) {
      r.result = BasinResult::kFell;
      return r;
    }
    if (success.contains(x)) {
      r.result = BasinResult::kSuccess;
      return r;
    }
    if (k >= steps) {
      r.result = BasinResult::kTimeout;
      return r;
    }
    const SensorFrame f = board.sense(x, t_us);
    const Vector6 measured = bridge.update(f);
    const double demanded = law.voltage(measured);
    const double u = board.actuate(SensorBridge::voltage_to_board(demanded, u0, board.supply_mv()), true);
    r.max_abs_u = std::max(r.max_abs_u, std::abs(u));
    if (sim.step(u, dt) != StepStatus::kOk) {
      r.result = BasinResult::kSolverFailure;
      return r;
    }
    t_us += o.period_us;
  }
}

}  // namespace segway::hw
