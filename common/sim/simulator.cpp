#include "sim/simulator.h"

#include <cmath>
#include <stdexcept>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

namespace segway {
namespace {

// The math layer does no I/O: CVODE's messages are dropped; return codes carry the failure.
void silent_error_handler(int, const char*, const char*, char*, void*) {}

void check(int flag, const char* what) {
  if (flag < 0) throw std::runtime_error(std::string("SUNDIALS: ") + what + " failed");
}

}  // namespace

struct SimulatorRhs {
  static int call(realtype, N_Vector y, N_Vector ydot, void* user) {
    return static_cast<const Simulator*>(user)->evaluate(N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
  }
  /// Forward-difference Jacobian on fixed-size Eigen types. CVODE's own difference-quotient
  /// Jacobian clones an N_Vector on every call (a heap allocation per Newton setup).
  static int jacobian(realtype, N_Vector y, N_Vector fy, SUNMatrix J, void* user, N_Vector, N_Vector, N_Vector) {
    const auto* self = static_cast<const Simulator*>(user);
    const Eigen::Map<const Vector6> x(N_VGetArrayPointer(y));
    const Eigen::Map<const Vector6> f0(N_VGetArrayPointer(fy));
    for (int j = 0; j < 6; ++j) {
      const double h = 1.4901161193847656e-08 * std::max(1.0, std::abs(x[j]));  // √ε scaled
      Vector6 xp = x;
      xp[j] += h;
      Vector6 fp;
      if (self->evaluate(xp.data(), fp.data()) != 0) return 1;
      Eigen::Map<Vector6>(SUNDenseMatrix_Column(J, j)) = (fp - f0) / h;
    }
    return 0;
  }
};

Simulator::Simulator(const SegwayModel& model, const SimulatorOptions& options) : model_(model), options_(options) {
  if (!(options_.rtol > 0 && options_.atol > 0 && options_.max_steps > 0 && options_.rk4_max_step > 0))
    throw std::invalid_argument("simulator tolerances, max_steps and rk4_max_step must be > 0");
  try {
    SUNContext ctx = nullptr;
    check(SUNContext_Create(nullptr, &ctx), "SUNContext_Create");
    ctx_ = ctx;
    N_Vector y = N_VNew_Serial(6, ctx);
    y_ = y;
    if (!y) throw std::runtime_error("SUNDIALS: N_VNew_Serial failed");
    N_VConst(0.0, y);
    cvode_ = CVodeCreate(CV_BDF, ctx);
    if (!cvode_) throw std::runtime_error("SUNDIALS: CVodeCreate failed");
    check(CVodeSetErrHandlerFn(cvode_, silent_error_handler, nullptr), "CVodeSetErrHandlerFn");
    check(CVodeInit(cvode_, &SimulatorRhs::call, 0.0, y), "CVodeInit");
    check(CVodeSetUserData(cvode_, this), "CVodeSetUserData");
    check(CVodeSStolerances(cvode_, options_.rtol, options_.atol), "CVodeSStolerances");
    check(CVodeSetMaxNumSteps(cvode_, options_.max_steps), "CVodeSetMaxNumSteps");
    SUNMatrix A = SUNDenseMatrix(6, 6, ctx);
    A_ = A;
    if (!A) throw std::runtime_error("SUNDIALS: SUNDenseMatrix failed");
    SUNLinearSolver ls = SUNLinSol_Dense(y, A, ctx);
    ls_ = ls;
    if (!ls) throw std::runtime_error("SUNDIALS: SUNLinSol_Dense failed");
    check(CVodeSetLinearSolver(cvode_, ls, A), "CVodeSetLinearSolver");
    check(CVodeSetJacFn(cvode_, &SimulatorRhs::jacobian), "CVodeSetJacFn");
  } catch (...) {
    release();  // the destructor does not run for a half-built object
    throw;
  }
}

Simulator::~Simulator() { release(); }

void Simulator::release() noexcept {
  if (cvode_) CVodeFree(&cvode_);
  if (ls_) SUNLinSolFree(static_cast<SUNLinearSolver>(ls_));
  if (A_) SUNMatDestroy(static_cast<SUNMatrix>(A_));
  if (y_) N_VDestroy(static_cast<N_Vector>(y_));
  if (ctx_) {
    SUNContext ctx = static_cast<SUNContext>(ctx_);
    SUNContext_Free(&ctx);
  }
  cvode_ = ls_ = A_ = y_ = ctx_ = nullptr;
}

int Simulator::evaluate(const double* x_raw, double* dx_raw) const noexcept {
  const Eigen::Map<const Vector6> x(x_raw);
  Eigen::Map<Vector6> dx(dx_raw);
  const double u = law_ ? law_->voltage(x) : held_u_;
  dx = model_.derivative(x, u, disturbance_);
  return dx.allFinite() ? 0 : 1;  // positive: recoverable, CVODE retries with a smaller step
}

void Simulator::set_disturbance(const Vector3& q) noexcept {
  if (q == disturbance_) return;
  disturbance_ = q;
  needs_reinit_ = true;  // the right-hand side is discontinuous here
}

void Simulator::reset(double t0, const Vector6& x0) {
  t_ = t0;
  x_ = x0;
  needs_reinit_ = true;
}

void Simulator::reinit() {
  N_Vector y = static_cast<N_Vector>(y_);
  Eigen::Map<Vector6>(N_VGetArrayPointer(y)) = x_;
  CVodeReInit(cvode_, t_, y);
  needs_reinit_ = false;
}

StepStatus Simulator::step(double u, double dt) {
  if (!std::isfinite(u) || !(dt > 0.0) || !std::isfinite(dt)) return StepStatus::kInvalidInput;
  if (options_.integrator == Integrator::kRk4) return step_rk4(u, dt);
  if (u != held_u_ || needs_reinit_) {
    held_u_ = u;
    reinit();
  }
  const double t_out = t_ + dt;
  CVodeSetStopTime(cvode_, t_out);
  N_Vector y = static_cast<N_Vector>(y_);
  double t_reached = t_;
  const int flag = CVode(cvode_, t_out, y, &t_reached, CV_NORMAL);
  if (flag < 0) {
    needs_reinit_ = true;  // state stays at the last good value
    return StepStatus::kSolverFailure;
  }
  t_ = t_out;  // CVODE stops exactly at the stop time
  x_ = Eigen::Map<const Vector6>(N_VGetArrayPointer(y));
  return StepStatus::kOk;
}

StepStatus Simulator::step_rk4(double u, double dt) noexcept {
  // Classic RK4 on equal sub-steps no longer than rk4_max_step; u is constant over dt (the
  // zero-order hold), so there is no discontinuity inside.
  held_u_ = u;
  needs_reinit_ = true;  // a later CVODE call starts afresh from this state
  const auto n = static_cast<long>(std::ceil(dt / options_.rk4_max_step - 1e-9));
  const long steps = n < 1 ? 1 : n;
  const double h = dt / static_cast<double>(steps);
  Vector6 x = x_;
  for (long i = 0; i < steps; ++i) x = rk4_step(model_, x, u, h, disturbance_);
  if (!x.allFinite()) return StepStatus::kSolverFailure;  // state stays at the last good value
  x_ = x;
  t_ += dt;
  return StepStatus::kOk;
}

bool Simulator::begin_closed_loop(const ControlLaw& law, double t_end) {
  law_ = &law;
  reinit();
  if (CVodeSetStopTime(cvode_, t_end) < 0) {
    end_closed_loop();
    return false;
  }
  return true;
}

int Simulator::one_step(double t_end) {
  N_Vector y = static_cast<N_Vector>(y_);
  double t_reached = t_;
  const int flag = CVode(cvode_, t_end, y, &t_reached, CV_ONE_STEP);
  if (flag < 0) return flag;
  t_ = t_reached;
  x_ = Eigen::Map<const Vector6>(N_VGetArrayPointer(y));
  return flag;
}

void Simulator::end_closed_loop() {
  law_ = nullptr;
  needs_reinit_ = true;  // the held-input mode restarts from the current state
}

}  // namespace segway
