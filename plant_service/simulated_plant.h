#pragma once
/// @file
/// The simulated plant: the nonlinear model (7) integrated by CVODE (common/sim).
///
/// Zero-order hold from the instant of each write: in real time, write(u) first integrates
/// up to now with the voltage held so far, then holds u; read() waits for the next tick of
/// the backend's own timer and integrates up to it. Plant time is wall time since
/// activate(): after an overrun the skipped time is integrated too (the machine did not
/// stop). In lockstep, read() integrates exactly one period with the last voltage written.
///
/// A scenario (plant_scenario.h) may change the plant during the run: a rider step swaps, at
/// its instant, to a second model and integrator built at construction, with the state
/// carried over, so the loop thread allocates nothing for it; a push holds an external torque
/// on a link over its interval (scheduled, or started by request_push() from SIGUSR1).

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <memory>

#include "plant_backend.h"
#include "plant_scenario.h"
#include "sim/simulator.h"
#include "timing/periodic.h"

namespace segway::plant {

class SimulatedPlant final : public PlantBackend {
 public:
  /// @throws std::invalid_argument when the scenario's second model is not physical.
  SimulatedPlant(const SegwayModel& model, const SimulatorOptions& options, const PlantScenario& scenario = {})
      : sim_(model, options), scenario_(scenario) {
    if (scenario_.rider) {
      after_model_ = std::make_unique<SegwayModel>(after_rider_step(model.params(), *scenario_.rider));
      after_sim_ = std::make_unique<Simulator>(*after_model_, options);
    }
  }

  const char* name() const noexcept override { return "simulated"; }

  BackendError configure(const BackendSetup& setup) override {
    setup_ = setup;
    sim_.reset(0.0, setup.x0);
    active_ = &sim_;
    if (after_sim_) {
      // CVODE allocates on its first integration: do it here, off the loop, once.
      after_sim_->reset(0.0, setup.x0);
      if (after_sim_->step(0.0, 1e-6) != StepStatus::kOk) return fail(BackendError::kSolver, "the rider step's model does not integrate");
    }
    step_pending_ = scenario_.rider.has_value();
    step_applied_at_ = NAN;
    signal_push_start_ = -1;
    push_requests_seen_ = push_requests_.load(std::memory_order_relaxed);
    pushes_signalled_ = 0;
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
      if (!integrate(static_cast<double>(setup_.period_ns) * 1e-9)) return solver_fault();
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
    m.t = active_->time();
    m.x = active_->state();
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
    const SegwayParams& mp = sim_.model().params();
    // The physics it integrated (with --plant-set, not the config's model).
    nlohmann::json j = {{"name", name()},
                        {"integrator", "CVODE"},
                        {"timer_overruns", overruns_},
                        {"model", {{"m1", mp.m1}, {"m2", mp.m2}, {"l", mp.l}, {"c0", mp.c0}, {"b0", mp.b0},
                                   {"c_u", mp.motor.c_u}, {"c_v", mp.motor.c_v}, {"R", mp.R}}}};
    if (!scenario_.text.empty()) j["scenario"] = {{"text", scenario_.text}};
    if (scenario_.rider) {
      j["scenario"]["rider_m2_before"] = sim_.model().params().m2;
      j["scenario"]["rider_m2_after"] = after_model_->params().m2;
      j["scenario"]["rider_step_at_t"] = std::isfinite(step_applied_at_) ? nlohmann::json(step_applied_at_) : nlohmann::json(nullptr);
    }
    if (!scenario_.pushes.empty()) {
      const double now = active_->time();
      int done = 0;
      for (const Push& p : scenario_.pushes) done += p.t <= now;
      j["scenario"]["pushes_scheduled"] = scenario_.pushes.size();
      j["scenario"]["pushes_reached"] = done;
    }
    if (scenario_.signal_push) {
      nlohmann::json at = nlohmann::json::array();
      for (std::uint64_t i = 0; i < std::min<std::uint64_t>(pushes_signalled_, kPushLog); ++i) at.push_back(push_log_[i]);
      j["scenario"]["pushes_signalled"] = pushes_signalled_;
      j["scenario"]["pushes_signalled_at_t"] = at;  // the first kPushLog
    }
    return j;
  }
  /// The plant time the rider step took effect (NaN: not yet, or none).
  double rider_step_at() const noexcept { return step_applied_at_; }
  /// Asks for the scenario's signalled push (from a signal handler: one lock-free atomic
  /// increment); it starts at the next integration. Without one in the scenario: ignored.
  void request_push() noexcept { push_requests_.fetch_add(1, std::memory_order_relaxed); }
  std::uint64_t pushes_signalled() const noexcept { return pushes_signalled_; }

 private:
  /// Integrates up to wall instant ns with the held voltage (never backwards).
  bool advance_to(std::int64_t ns) noexcept {
    if (ns <= last_ns_) return true;
    const double dt = static_cast<double>(ns - last_ns_) * 1e-9;
    last_ns_ = ns;
    return integrate(dt);
  }
  /// dt of plant time with the held voltage. The scenario's instants inside dt split it: the
  /// rider step (up to it on the first model, on from it on the second, the state carried
  /// over) and each push's start and end (the push's torque held in between).
  /// A split closer than this to either end of dt is not made (CVODE cannot step a few ulps
  /// of plant time: a step on a period's boundary, t = 4 s after 4000 periods of 1 ms, lands
  /// 1e-16 s from it): the whole dt goes to the nearer side.
  static constexpr double kSplitTolerance = 1e-9;
  bool integrate(double dt) noexcept {
    take_signalled_push();
    while (dt > 0) {
      const double t = active_->time();
      if (step_pending_ && t >= scenario_.rider->t - kSplitTolerance) swap_model();
      double chunk = dt;
      const double next = next_instant_after(t + kSplitTolerance);
      if (next - t < dt - kSplitTolerance) chunk = next - t;  // what is left after it is > tolerance
      active_->set_disturbance(disturbance_at(t + 0.5 * chunk));
      if (active_->step(u_, chunk) != StepStatus::kOk) return false;
      dt -= chunk;
    }
    if (step_pending_ && active_->time() >= scenario_.rider->t - kSplitTolerance) swap_model();
    return true;
  }
  void swap_model() noexcept {
    after_sim_->reset(active_->time(), active_->state());
    active_ = after_sim_.get();
    step_pending_ = false;
    step_applied_at_ = active_->time();
  }
  /// The first scenario instant later than t (+inf: none).
  double next_instant_after(double t) const noexcept {
    double next = INFINITY;
    if (step_pending_ && scenario_.rider->t > t) next = scenario_.rider->t;
    auto consider = [&](double start, double duration) {
      if (start > t) next = std::min(next, start);
      else if (start + duration > t) next = std::min(next, start + duration);
    };
    for (const Push& p : scenario_.pushes) consider(p.t, p.duration);
    if (signal_push_start_ >= 0) consider(signal_push_start_, scenario_.signal_push->duration);
    return next;
  }
  /// The generalised force of the pushes acting at plant time t.
  Vector3 disturbance_at(double t) const noexcept {
    Vector3 q = Vector3::Zero();
    auto add = [&](const Push& p, double start) {
      if (t >= start && t < start + p.duration) q[p.link] += p.torque;
    };
    for (const Push& p : scenario_.pushes) add(p, p.t);
    if (signal_push_start_ >= 0) add(*scenario_.signal_push, signal_push_start_);
    return q;
  }
  /// A SIGUSR1 since the last integration starts the signalled push now.
  void take_signalled_push() noexcept {
    if (!scenario_.signal_push) return;
    const std::uint32_t requested = push_requests_.load(std::memory_order_relaxed);
    if (requested == push_requests_seen_) return;
    push_requests_seen_ = requested;
    signal_push_start_ = active_->time();
    if (pushes_signalled_ < kPushLog) push_log_[pushes_signalled_] = signal_push_start_;
    ++pushes_signalled_;
  }
  BackendError solver_fault() noexcept {
    std::snprintf(detail_, sizeof detail_, "CVODE could not advance the model at t = %.6f s", active_->time());
    return BackendError::kSolver;
  }
  BackendError fail(BackendError e, const char* what) noexcept {
    std::snprintf(detail_, sizeof detail_, "%s", what);
    return e;
  }

  Simulator sim_;
  PlantScenario scenario_;
  std::unique_ptr<SegwayModel> after_model_;  ///< the plant after the rider step
  std::unique_ptr<Simulator> after_sim_;
  Simulator* active_ = &sim_;
  bool step_pending_ = false;
  double step_applied_at_ = NAN;
  static constexpr std::size_t kPushLog = 256;
  std::atomic<std::uint32_t> push_requests_{0};  ///< SIGUSR1s (request_push)
  std::uint32_t push_requests_seen_ = 0;
  double signal_push_start_ = -1;                  ///< plant time of the signalled push (-1: none yet)
  std::uint64_t pushes_signalled_ = 0;
  std::array<double, kPushLog> push_log_{};        ///< their start times, the first kPushLog
  BackendSetup setup_{};
  bool configured_ = false;
  bool first_read_ = true;
  double u_ = 0.0;
  std::int64_t origin_ns_ = 0, last_ns_ = 0, next_tick_ns_ = 0;
  std::uint64_t overruns_ = 0;
  char detail_[160] = "";
};

}  // namespace segway::plant
