#pragma once
/// @file
/// The simulated plant: the nonlinear model (7) integrated by CVODE (common/sim).
///
/// Zero-order hold from the instant of each write: in real time, write(u) first integrates
/// up to now with the voltage held so far, then holds u; read() waits for the next tick of
/// the backend's own timer and integrates up to it. Plant time is wall time since
/// activate(): after an overrun the skipped time is integrated too (the machine did not
/// stop). In lockstep, read() integrates exactly one period with the last voltage written.

#include <cstdio>

#include "plant_backend.h"
#include "sim/simulator.h"
#include "timing/periodic.h"

namespace segway::plant {

class SimulatedPlant final : public PlantBackend {
 public:
  SimulatedPlant(const SegwayModel& model, const SimulatorOptions& options) : sim_(model, options) {}

  const char* name() const noexcept override { return "simulated"; }
  bool simulated() const noexcept override { return true; }

  BackendError configure(const BackendSetup& setup) override {
    setup_ = setup;
    sim_.reset(0.0, setup.x0);
    u_ = 0.0;
    configured_ = true;
    return BackendError::kNone;
  }

  BackendError activate() override {
    if (!configured_) return fail(BackendError::kConfig, "activate before configure");
    origin_ns_ = timing::monotonic_ns();
    last_ns_ = origin_ns_;
    next_tick_ns_ = origin_ns_;
    first_read_ = true;
    return BackendError::kNone;
  }

  void deactivate() noexcept override { u_ = 0.0; }

  BackendError read(Measurement& m) noexcept override {
    if (first_read_) {
      first_read_ = false;
    } else if (setup_.lockstep) {
      if (sim_.step(u_, static_cast<double>(setup_.period_ns) * 1e-9) != StepStatus::kOk) return solver_fault();
    } else {
      next_tick_ns_ += setup_.period_ns;
      const std::int64_t now = timing::monotonic_ns();
      if (now > next_tick_ns_) {  // overran: on to the next future tick
        const std::int64_t missed = (now - next_tick_ns_) / setup_.period_ns + 1;
        overruns_ += static_cast<std::uint64_t>(missed);
        next_tick_ns_ += missed * setup_.period_ns;
      }
      timing::sleep_until_ns(next_tick_ns_);
      if (!advance_to(next_tick_ns_)) return solver_fault();
    }
    m.t = sim_.time();
    m.x = sim_.state();
    // The measurement stands for the tick, but a simulated sensor delivers it when the
    // integration is done: that instant is the stamp (as a real sensor's readout would be).
    m.stamp_ns = timing::monotonic_ns();
    m.next_due_ns = setup_.lockstep ? 0 : next_tick_ns_ + setup_.period_ns;
    return BackendError::kNone;
  }

  BackendError write(double u) noexcept override {
    if (!setup_.lockstep && !advance_to(timing::monotonic_ns())) return solver_fault();
    u_ = u;
    return BackendError::kNone;
  }

  void safe_state() noexcept override { write(0.0); }

  const char* error_detail() const noexcept override { return detail_; }
  /// The wall instant of plant time 0 (set by activate()).
  std::int64_t origin_ns() const noexcept { return origin_ns_; }

  nlohmann::json summary() const override {
    return {{"name", name()}, {"integrator", "CVODE"}, {"timer_overruns", overruns_}};
  }

 private:
  /// Integrates up to wall instant ns with the held voltage (never backwards).
  bool advance_to(std::int64_t ns) noexcept {
    if (ns <= last_ns_) return true;
    const double dt = static_cast<double>(ns - last_ns_) * 1e-9;
    last_ns_ = ns;
    return sim_.step(u_, dt) == StepStatus::kOk;
  }
  BackendError solver_fault() noexcept {
    std::snprintf(detail_, sizeof detail_, "CVODE could not advance the model at t = %.6f s", sim_.time());
    return BackendError::kSolver;
  }
  BackendError fail(BackendError e, const char* what) noexcept {
    std::snprintf(detail_, sizeof detail_, "%s", what);
    return e;
  }

  Simulator sim_;
  BackendSetup setup_{};
  bool configured_ = false;
  bool first_read_ = true;
  double u_ = 0.0;
  std::int64_t origin_ns_ = 0, last_ns_ = 0, next_tick_ns_ = 0;
  std::uint64_t overruns_ = 0;
  char detail_[160] = "";
};

}  // namespace segway::plant
