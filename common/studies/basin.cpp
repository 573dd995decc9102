#include "studies/basin.h"

#include <cmath>
#include <random>
#include <stdexcept>

#include "analysis/lyapunov.h"
#include "control/law_factory.h"
#include "studies/parallel.h"

namespace segway {
namespace {

/// Runs body(index, simulator) for every index in [0, total) on `threads` threads; progress
/// from the caller's thread every 100 points, and at the end.
template <class Body>
void parallel_points(const SegwayModel& model, const SimulatorOptions& options, int total, int threads,
                     const Progress& progress, Body&& body) {
  parallel_for(
      total, threads, [&] { return Simulator(model, options); }, body,
      [&](int done, bool on_caller) {
        if (on_caller && progress && done % 100 == 0) progress(done, total);
      });
  if (progress) progress(total, total);
}

std::vector<BasinPoint> grid_points(const ControllabilityRegion& region, const BasinGrid& grid) {
  if (grid.n_phi1 < 2 || grid.n_omega1 < 2) throw std::invalid_argument("basin grid needs at least 2x2 points");
  if (!(grid.horizon > 0)) throw std::invalid_argument("basin horizon must be > 0");
  std::vector<BasinPoint> points(static_cast<size_t>(grid.n_phi1 * grid.n_omega1));
  for (std::size_t idx = 0; idx < points.size(); ++idx) {
    points[idx] = grid.point(int(idx));
    points[idx].inside_strip = region.margin(start_state(points[idx])) < 1.0;
  }
  return points;
}
}  // namespace

BasinPoint BasinGrid::point(int idx) const {
  const int i = idx % n_phi1, j = idx / n_phi1;
  return {phi1_min + (phi1_max - phi1_min) * i / (n_phi1 - 1), omega1_min + (omega1_max - omega1_min) * j / (n_omega1 - 1),
          false, BasinResult::kTimeout};
}

Vector6 start_state(const BasinPoint& p) {
  Vector6 q = Vector6::Zero();
  q[kPhi1] = p.phi1;
  q[kOmega1] = p.omega1;
  return q;
}

BasinGrid BasinGrid::around(const ControllabilityRegion& region, int n_phi1, int n_omega1, double scale) {
  if (!(std::isfinite(region.limit_angle) && std::isfinite(region.limit_rate)))
    throw std::invalid_argument("basin grid: the region does not cross the phi1 or omega1 axis");
  BasinGrid g;
  g.phi1_min = -scale * region.limit_angle;
  g.phi1_max = scale * region.limit_angle;
  g.omega1_min = -scale * region.limit_rate;
  g.omega1_max = scale * region.limit_rate;
  g.n_phi1 = n_phi1;
  g.n_omega1 = n_omega1;
  return g;
}

SuccessSet make_success_set(const SegwayModel& model, const ControlLaw& law, const SuccessLimits& limits) {
  const LinearModel lin = linearize(model);
  const Eigen::Matrix<double, 1, 6> K = linear_gain(law);
  const Matrix6 Acl = lin.A - lin.B * K;
  SuccessSet s;
  s.P = solve_lyapunov(Acl, Matrix6::Identity());
  const Matrix6 Pinv = s.P.inverse();
  // max of (w·q)² over qᵀPq ≤ c is c·wᵀP⁻¹w.
  const Vector6 k = K.transpose();
  const double u0 = model.params().motor.u0;
  double level = u0 * u0 / k.dot(Pinv * k);
  level = std::min(level, limits.angle * limits.angle / Pinv(kPhi1, kPhi1));
  level = std::min(level, limits.angle * limits.angle / Pinv(kPhi2, kPhi2));
  level = std::min(level, limits.wheel * limits.wheel / Pinv(kPhi0, kPhi0));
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

double certify_success_set(const SegwayModel& model, const ControlLaw& law, const SuccessSet& set, int samples,
                           double fraction) {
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

BasinResult simulate_to_success(Simulator& sim, const ControlLaw& law, const SuccessSet& success, const Vector6& x0,
                                double horizon, double fall_angle, double* end_time) {
  sim.reset(0.0, x0);
  BasinResult result = BasinResult::kTimeout;
  if (success.contains(x0)) result = BasinResult::kSuccess;
  else {
    const RunOutcome outcome = sim.run_closed_loop(law, horizon, [&](double, const Vector6& x) {
      if (std::abs(x[kPhi1]) > fall_angle || std::abs(x[kPhi2]) > fall_angle) {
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
  }
  if (end_time) *end_time = sim.time();
  return result;
}

BasinMap compute_basin(const SegwayModel& model, const ControlLaw& law, const ControllabilityRegion& region,
                       const BasinGrid& grid, const SimulatorOptions& sim_options, const Progress& progress,
                       const SuccessLimits& limits) {
  BasinMap map;
  map.points = grid_points(region, grid);
  map.success_set = make_success_set(model, law, limits);
  parallel_points(model, sim_options, int(map.points.size()), grid.threads, progress, [&](int idx, Simulator& sim) {
    BasinPoint& p = map.points[static_cast<size_t>(idx)];
    p.result = simulate_to_success(sim, law, map.success_set, start_state(p), grid.horizon, grid.fall_angle, &p.time);
  });
  for (const BasinPoint& p : map.points) {
    const bool ok = p.result == BasinResult::kSuccess;
    map.success += ok;
    map.inside_strip += p.inside_strip;
    map.inside_and_success += ok && p.inside_strip;
  }
  return map;
}

DomainMap compute_domain(const SegwayModel& model, const std::vector<const ControlLaw*>& finishers,
                         const ControllabilityRegion& region, const BasinGrid& grid, const DomainSearch& search,
                         const SimulatorOptions& sim_options, const Progress& progress, const SuccessLimits& limits) {
  if (finishers.empty()) throw std::invalid_argument("the domain search needs at least one finishing law");
  if (!(search.bang_step > 0) || search.bang_max < 0) throw std::invalid_argument("bang_step must be > 0, bang_max >= 0");
  std::vector<SuccessSet> sets;
  for (const ControlLaw* law : finishers) sets.push_back(make_success_set(model, *law, limits));
  DomainMap map;
  map.points = grid_points(region, grid);
  const double u0 = model.params().motor.u0;
  const int n_bang = int(std::floor(search.bang_max / search.bang_step + 1e-9));
  parallel_points(model, sim_options, int(map.points.size()), grid.threads, progress, [&](int idx, Simulator& sim) {
    BasinPoint& p = map.points[static_cast<size_t>(idx)];
    const Vector6 x0 = start_state(p);
    BasinResult last = BasinResult::kTimeout;
    auto finish_from = [&](const Vector6& x, double t_used) {
      for (std::size_t f = 0; f < finishers.size(); ++f) {
        last = simulate_to_success(sim, *finishers[f], sets[f], x, grid.horizon - t_used, grid.fall_angle);
        if (last == BasinResult::kSuccess) return true;
      }
      return false;
    };
    if (finish_from(x0, 0.0)) {
      p.result = BasinResult::kSuccess;
      return;
    }
    // The constant bang that lowers the margin at x0 (one mode: −u0·sign(e·q0)), its opposite,
    // and with two modes the bang that re-chooses its sign every step (sequence 2).
    const double u_first = region.steepest_voltage(x0, u0);
    const int sequences = (search.both_signs ? 2 : 1) + (region.modes == 2 && search.steepest ? 1 : 0);
    for (int s = 0; s < sequences; ++s) {
      const bool steepest = s == (search.both_signs ? 2 : 1);
      const double u_const = s == 0 ? u_first : -u_first;
      // Integrate the bang phase once, handing each intermediate state to the finishers.
      Vector6 x = x0;
      for (int b = 1; b <= n_bang; ++b) {
        sim.reset(0.0, x);
        const double u = steepest ? region.steepest_voltage(x, u0) : u_const;
        if (sim.step(u, search.bang_step) != StepStatus::kOk) break;
        x = sim.state();
        if (std::abs(x[kPhi1]) > grid.fall_angle || std::abs(x[kPhi2]) > grid.fall_angle) break;
        if (finish_from(x, b * search.bang_step)) {
          p.result = BasinResult::kSuccess;
          return;
        }
      }
    }
    p.result = last;
  });
  for (const BasinPoint& p : map.points) {
    const bool ok = p.result == BasinResult::kSuccess;
    map.recoverable += ok;
    map.inside_strip += p.inside_strip;
    map.inside_and_recoverable += ok && p.inside_strip;
  }
  map.area = map.recoverable * grid.cell();
  return map;
}

double domain_coverage(const BasinMap& basin, const DomainMap& domain) {
  if (basin.points.size() != domain.points.size()) throw std::invalid_argument("basin and domain grids differ");
  int in_domain = 0, both = 0;
  for (std::size_t i = 0; i < basin.points.size(); ++i) {
    const bool d = domain.points[i].result == BasinResult::kSuccess;
    in_domain += d;
    both += d && basin.points[i].result == BasinResult::kSuccess;
  }
  return in_domain ? double(both) / in_domain : 0.0;
}

}  // namespace segway
