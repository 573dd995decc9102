#pragma once
/// @file
/// The nonlinear plant (7) integrated by SUNDIALS CVODE behind one RAII class.

#include <cstdint>

#include "control/control_law.h"
#include "model/segway_model.h"

namespace segway {

/// How step() integrates. CVODE (BDF, adaptive) is the reference; RK4 with a fixed step is
/// the cheap one for a real-time plant at high rates: no re-initialisation at each voltage
/// change, a known cost per period (checked against CVODE on the Fig. 4 transient in
/// tests/unit/test_model.cpp). run_closed_loop() always uses CVODE.
enum class Integrator : std::uint8_t { kCvode, kRk4 };

struct SimulatorOptions {
  double rtol = 1e-10;   ///< CVODE relative tolerance
  double atol = 1e-12;   ///< CVODE absolute tolerance
  long max_steps = 100000;  ///< internal steps per call before giving up
  Integrator integrator = Integrator::kCvode;
  double rk4_max_step = 5e-5;  ///< RK4: longest sub-step [s]; a step of dt takes ceil(dt / this) sub-steps
};

/// Status of a step: the loop checks it; no exception is thrown after construction.
enum class StepStatus : std::uint8_t { kOk, kSolverFailure, kInvalidInput };

/// Why a closed-loop run stopped.
enum class RunOutcome : std::uint8_t { kHorizon, kStopped, kSolverFailure };

/// Integrates the segway with CVODE (BDF, dense Newton with difference-quotient Jacobian).
///
/// Zero-order hold: step(u, dt) holds u constant over [t, t+dt]. CVODE is re-initialised
/// only when u differs from the held value (the right-hand side is discontinuous there),
/// never stepped past t+dt, and allocates nothing per step: all SUNDIALS memory is created
/// in the constructor.
class Simulator {
 public:
  /// @throws std::runtime_error when SUNDIALS cannot be set up; std::invalid_argument on bad options.
  Simulator(const SegwayModel& model, const SimulatorOptions& options = {});
  ~Simulator();
  // Owns SUNDIALS memory (context, vector, solver) that must be freed exactly once.
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  /// Sets time and state; the next step starts a fresh integration.
  void reset(double t0, const Vector6& x0);

  /// Advances dt seconds holding voltage u (no saturation here: the caller applies (6)).
  StepStatus step(double u, double dt);
  /// An external generalised force held, like u, over every later step until changed
  /// (SegwayModel::derivative's `external`; zero at construction). A change re-initialises
  /// CVODE at the next step, as a change of u does.
  void set_disturbance(const Vector3& q) noexcept;

  /// Runs u = law(x) continuously (the law inside the right-hand side) until t_end, or until
  /// stop(t, x) returns true after an internal step. For analysis, not for the real-time loop.
  template <class StopPredicate>
  RunOutcome run_closed_loop(const ControlLaw& law, double t_end, StopPredicate&& stop);

  double time() const { return t_; }
  const Vector6& state() const { return x_; }
  const SegwayModel& model() const { return model_; }

 private:
  friend struct SimulatorRhs;  // the CVODE callback in simulator.cpp
  int evaluate(const double* x, double* dx) const noexcept;
  StepStatus step_rk4(double u, double dt) noexcept;
  bool begin_closed_loop(const ControlLaw& law, double t_end);
  int one_step(double t_end);  // CVode in ONE_STEP mode; copies the state to x_
  void end_closed_loop();
  void reinit();
  void release() noexcept;

  const SegwayModel& model_;
  SimulatorOptions options_;
  void* ctx_ = nullptr;     // SUNContext
  void* y_ = nullptr;       // N_Vector
  void* A_ = nullptr;       // SUNMatrix
  void* ls_ = nullptr;      // SUNLinearSolver
  void* cvode_ = nullptr;   // CVODE memory
  double t_ = 0.0;
  Vector6 x_ = Vector6::Zero();
  double held_u_ = 0.0;
  Vector3 disturbance_ = Vector3::Zero();
  const ControlLaw* law_ = nullptr;  // closed-loop mode when set
  bool needs_reinit_ = true;
};

template <class StopPredicate>
RunOutcome Simulator::run_closed_loop(const ControlLaw& law, double t_end, StopPredicate&& stop) {
  if (!begin_closed_loop(law, t_end)) return RunOutcome::kSolverFailure;
  RunOutcome outcome = RunOutcome::kHorizon;
  while (t_ < t_end) {
    if (one_step(t_end) < 0) {
      outcome = RunOutcome::kSolverFailure;
      break;
    }
    if (stop(t_, x_)) {
      outcome = RunOutcome::kStopped;
      break;
    }
  }
  end_closed_loop();
  return outcome;
}

}  // namespace segway
