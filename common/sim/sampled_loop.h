#pragma once
/// @file
/// The digital loop the services run, offline: at each sample k the law sees x_k, the plant
/// holds u_k = sat(law(x_k)) for one period. The DDS lockstep run must reproduce it exactly.

#include "control/control_law.h"
#include "sim/simulator.h"

namespace segway {

/// One sample of a sampled-loop run: the state at t and the voltage applied from t on.
struct LoopSample {
  double t;
  Vector6 x;
  double u;
};

/// Runs `steps` periods from the simulator's current state. The voltage actually applied is
/// clamped to |u| ≤ u0 when clamp is true (the plant's bound (6)). on_sample(const LoopSample&)
/// is called before each step and once after the last. Returns the first non-OK status.
template <class OnSample>
StepStatus run_sampled_loop(Simulator& sim, const ControlLaw& law, double period, long steps, bool clamp,
                            OnSample&& on_sample) {
  const double u0 = sim.model().params().motor.u0;
  for (long k = 0; k < steps; ++k) {
    const double demanded = law.voltage(sim.state());
    const double u = clamp ? saturate(demanded, u0) : demanded;
    on_sample(LoopSample{sim.time(), sim.state(), u});
    const StepStatus s = sim.step(u, period);
    if (s != StepStatus::kOk) return s;
  }
  const double last = law.voltage(sim.state());
  on_sample(LoopSample{sim.time(), sim.state(), clamp ? saturate(last, u0) : last});
  return StepStatus::kOk;
}

}  // namespace segway
