#include "analysis/basin.h"

#include <atomic>
#include <cmath>
#include <random>
#include <stdexcept>
#include <thread>

#include "analysis/lyapunov.h"

namespace segway {

SuccessSet make_success_set(const SegwayModel& model, const LinearStateFeedback& law, double angle_limit) {
  const LinearModel lin = linearize(model);
  const Matrix6 Acl = lin.A - lin.B * law.gain();
  SuccessSet s;
  s.P = solve_lyapunov(Acl, Matrix6::Identity());
  const Matrix6 Pinv = s.P.inverse();
  // max of (w·q)² over qᵀPq ≤ c is c·wᵀP⁻¹w.
  const Vector6 k = law.gain().transpose();
  double level = law.u0() * law.u0() / k.dot(Pinv * k);
  level = std::min(level, angle_limit * angle_limit / Pinv(kPhi1, kPhi1));
  level = std::min(level, angle_limit * angle_limit / Pinv(kPhi2, kPhi2));
  s.level = level;
  for (int attempt = 0; attempt < 30; ++attempt) {
    bool decreasing = true;
    for (double fraction = 1.0; fraction > 1e-3 && decreasing; fraction *= 0.5)
      decreasing = certify_success_set(model, law, s, 2000, fraction) < 0.0;
    if (decreasing) return s;
    s.level *= 0.5;
  }
  throw std::domain_error("no neighbourhood of upright where the nonlinear closed loop provably converges");
}

double certify_success_set(const SegwayModel& model, const LinearStateFeedback& law, const SuccessSet& set,
                           int samples, double fraction) {
  const double level = set.level * fraction;
  // Boundary points q = sqrt(c)·L⁻ᵀ·z/|z|, P = L Lᵀ, z uniform on the unit sphere.
  const Eigen::LLT<Matrix6> llt(set.P);
  const Matrix6 L = llt.matrixL();
  std::mt19937_64 rng(12345);
  std::normal_distribution<double> normal;
  double worst = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < samples; ++i) {
    Vector6 z;
    for (int j = 0; j < 6; ++j) z[j] = normal(rng);
    z.normalize();
    const Vector6 q = std::sqrt(level) * L.transpose().triangularView<Eigen::Upper>().solve(z);
    const Vector6 dq = model.derivative(q, law.voltage(q));
    const double vdot = 2.0 * q.dot(set.P * dq);
    worst = std::max(worst, vdot / level);
  }
  return worst;
}

BasinMap compute_basin(const SegwayModel& model, const LinearStateFeedback& law, const ControllabilityStrip& strip,
                       const BasinGrid& grid, const SimulatorOptions& sim_options,
                       const std::function<void(int, int)>& progress) {
  if (grid.n_phi1 < 2 || grid.n_omega1 < 2) throw std::invalid_argument("basin grid needs at least 2x2 points");
  if (!(grid.horizon > 0)) throw std::invalid_argument("basin horizon must be > 0");
  const SuccessSet success = make_success_set(model, law);
  const int total = grid.n_phi1 * grid.n_omega1;
  BasinMap map;
  map.success_set = success;
  map.points.resize(static_cast<size_t>(total));
  for (int j = 0; j < grid.n_omega1; ++j)
    for (int i = 0; i < grid.n_phi1; ++i) {
      BasinPoint& p = map.points[static_cast<size_t>(j * grid.n_phi1 + i)];
      p.phi1 = grid.phi1_min + (grid.phi1_max - grid.phi1_min) * i / (grid.n_phi1 - 1);
      p.omega1 = grid.omega1_min + (grid.omega1_max - grid.omega1_min) * j / (grid.n_omega1 - 1);
      Vector6 q = Vector6::Zero();
      q[kPhi1] = p.phi1;
      q[kOmega1] = p.omega1;
      p.inside_strip = strip.margin(q) < 1.0;
      p.result = BasinResult::kTimeout;
    }

  std::atomic<int> next{0}, done{0};
  auto worker = [&](bool reports) {
    Simulator sim(model, sim_options);
    for (int idx = next++; idx < total; idx = next++) {
      BasinPoint& p = map.points[static_cast<size_t>(idx)];
      Vector6 q0 = Vector6::Zero();
      q0[kPhi1] = p.phi1;
      q0[kOmega1] = p.omega1;
      sim.reset(0.0, q0);
      BasinResult result = BasinResult::kTimeout;
      const RunOutcome outcome = sim.run_closed_loop(law, grid.horizon, [&](double, const Vector6& x) {
        if (std::abs(x[kPhi1]) > grid.fall_angle || std::abs(x[kPhi2]) > grid.fall_angle) {
          result = BasinResult::kFell;
          return true;
        }
        if (success.contains(x)) {
          result = BasinResult::kSuccess;
          return true;
        }
        return false;
      });
      if (outcome == RunOutcome::kSolverFailure) result = BasinResult::kSolverFailure;
      p.result = result;
      const int d = ++done;
      if (reports && progress && (d % 100 == 0 || d == total)) progress(d, total);
    }
  };
  const int n_threads = std::max(1, grid.threads);
  std::vector<std::thread> pool;
  for (int t = 1; t < n_threads; ++t) pool.emplace_back(worker, false);
  worker(true);
  for (auto& th : pool) th.join();
  if (progress) progress(total, total);

  for (const BasinPoint& p : map.points) {
    const bool ok = p.result == BasinResult::kSuccess;
    map.success += ok;
    map.inside_strip += p.inside_strip;
    map.inside_and_success += ok && p.inside_strip;
  }
  return map;
}

}  // namespace segway
