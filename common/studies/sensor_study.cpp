#include "studies/sensor_study.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "control/excitation.h"
#include "studies/parallel.h"

namespace segway::hw {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

void validate(const SensorSweepOptions& o) {
  require(!o.wheel_counts_per_rev.empty(), "wheel_counts_per_rev: needs at least one value");
  require(!o.imu_angle_noise_rad.empty(), "imu_angle_noise_rad: needs at least one value");
  for (std::uint32_t c : o.wheel_counts_per_rev) require(c > 0, "wheel_counts_per_rev: must be > 0");
  for (double s : o.imu_angle_noise_rad)
    require(std::isfinite(s) && s >= 0, "imu_angle_noise_rad: must be finite and >= 0");
  require(o.joint_factor > 0, "joint_factor: must be > 0");
  for (std::uint32_t c : o.wheel_counts_per_rev)
    require(o.joint_counts_per_rev > 0 || std::uint64_t(c) * o.joint_factor <= 0xFFFFFFFFull,
            "joint_factor: joint counts exceed u32");
  require(std::isfinite(o.rate_noise_per_angle) && o.rate_noise_per_angle >= 0,
          "rate_noise_per_angle: must be finite and >= 0");
  require(o.ideal_counts_per_rev > 0, "ideal_counts_per_rev: must be > 0");
  require(o.grid.n_phi1 >= 2 && o.grid.n_omega1 >= 2, "grid: needs at least 2x2 points");
  require(std::isfinite(o.grid.phi1_min) && std::isfinite(o.grid.phi1_max) && o.grid.phi1_max > o.grid.phi1_min &&
              std::isfinite(o.grid.omega1_min) && std::isfinite(o.grid.omega1_max) &&
              o.grid.omega1_max > o.grid.omega1_min,
          "grid: ranges must be finite with max > min");
  require(std::isfinite(o.line_step) && o.line_step > 0, "line_step: must be > 0");
  require(std::isfinite(o.line_resolution) && o.line_resolution > 0, "line_resolution: must be > 0");
  require(std::isfinite(o.line_max) && o.line_max >= o.line_step, "line_max: must be >= line_step");
  require(std::isfinite(o.loop.horizon) && o.loop.horizon > 0, "horizon: must be > 0");
  require(o.loop.period_us > 0, "period_us: must be > 0");
}

/// The line start (0, φ1, 0, 0, 0, 0), run index for its noise stream.
BasinResult run_line_point(Simulator& sim, const ControlLaw& law, const SuccessSet& success,
                           const BoardImperfections& board, const SensorSweepOptions& o, double phi1,
                           std::uint64_t run) {
  BoardModel b(board, sweep_run_seed(o.seed, run));
  Vector6 x0 = Vector6::Zero();
  x0[kPhi1] = phi1;
  return run_sensed_loop(sim, law, success, b, x0, o.loop).result;
}

/// From upright outwards on one side (sign ±1): the scan, then bisection of the gap.
double line_reach(Simulator& sim, const ControlLaw& law, const SuccessSet& success, const BoardImperfections& board,
                  const SensorSweepOptions& o, double sign, std::uint64_t run_base, int& runs) {
  double lo = 0, hi = -1;
  std::uint64_t k = 0;
  const int n = int(std::floor(o.line_max / o.line_step + 1e-9));
  for (int i = 1; i <= n; ++i) {
    const double phi = i * o.line_step;
    ++runs;
    if (run_line_point(sim, law, success, board, o, sign * phi, run_base + k++) != BasinResult::kSuccess) {
      hi = phi;
      break;
    }
    lo = phi;
  }
  if (hi < 0) return lo;  // caught all the way to line_max
  while (hi - lo > o.line_resolution) {
    const double mid = 0.5 * (lo + hi);
    ++runs;
    if (run_line_point(sim, law, success, board, o, sign * mid, run_base + k++) == BasinResult::kSuccess) lo = mid;
    else hi = mid;
  }
  return lo;
}

}  // namespace

std::uint64_t sweep_run_seed(std::uint64_t seed, std::uint64_t run) {
  return splitmix64(splitmix64(seed) ^ run);
}

SensorCell run_sensor_cell(const SegwayModel& model, const ControlLaw& law, const SuccessSet& success,
                           const ControllabilityStrip& strip, const BoardImperfections& board,
                           const SensorSweepOptions& o) {
  validate(o);
  hw::validate(board);
  const BasinGrid& g = o.grid;
  const int total = g.n_phi1 * g.n_omega1;
  std::vector<BasinResult> results(static_cast<std::size_t>(total), BasinResult::kTimeout);
  std::vector<char> inside(static_cast<std::size_t>(total), 0);
  // Tasks: the grid points, then the two sides of the line (each a sequential search).
  SensorCell c;
  double reach[2] = {0, 0};
  int line_runs[2] = {0, 0};
  parallel_for(total + 2, o.threads, [&] { return Simulator(model, o.sim); }, [&](int idx, Simulator& sim) {
    if (idx < total) {
      const Vector6 x0 = start_state(g.point(idx));
      inside[static_cast<std::size_t>(idx)] = strip.margin(x0) < 1.0;
      BoardModel b(board, sweep_run_seed(o.seed, std::uint64_t(idx)));
      results[static_cast<std::size_t>(idx)] = run_sensed_loop(sim, law, success, b, x0, o.loop).result;
    } else {
      const int side = idx - total;
      const std::uint64_t base = (std::uint64_t(1) << 32) + (std::uint64_t(side) << 20);
      reach[side] = line_reach(sim, law, success, board, o, side == 0 ? 1.0 : -1.0, base, line_runs[side]);
    }
  });
  for (int idx = 0; idx < total; ++idx) {
    const BasinResult r = results[static_cast<std::size_t>(idx)];
    c.caught += r == BasinResult::kSuccess;
    c.caught_inside_strip += r == BasinResult::kSuccess && inside[static_cast<std::size_t>(idx)];
    c.fell += r == BasinResult::kFell;
    c.timeout += r == BasinResult::kTimeout;
    c.solver_failure += r == BasinResult::kSolverFailure;
  }
  c.wheel_counts_per_rev = board.wheel_counts_per_rev;
  c.joint_counts_per_rev = board.joint_counts_per_rev;
  c.imu_angle_noise_rad = board.imu_angle_noise_rad;
  c.imu_rate_noise_rad_s = board.imu_rate_noise_rad_s;
  c.fraction = double(c.caught) / total;
  c.phi1_max_pos = reach[0];
  c.phi1_max_neg = reach[1];
  c.runs = total + line_runs[0] + line_runs[1];
  return c;
}

SensorSweep run_sensor_sweep(const SegwayModel& model, const ControlLaw& law, const ControllabilityStrip& strip,
                             const SensorSweepOptions& o, const SensorSweepProgress& progress) {
  validate(o);
  const SuccessSet success = make_success_set(model, law);
  SensorSweep s;
  s.grid_points = o.grid.n_phi1 * o.grid.n_omega1;
  const int total = 1 + int(o.wheel_counts_per_rev.size() * o.imu_angle_noise_rad.size());
  BoardImperfections ideal{.wheel_counts_per_rev = o.ideal_counts_per_rev,
                           .joint_counts_per_rev = o.ideal_counts_per_rev,
                           .supply_v = o.supply_v};
  s.baseline = run_sensor_cell(model, law, success, strip, ideal, o);
  s.baseline.ideal = true;
  s.baseline.ratio = 1.0;
  s.inside_strip = 0;
  for (int idx = 0; idx < s.grid_points; ++idx) s.inside_strip += strip.margin(start_state(o.grid.point(idx))) < 1.0;
  if (progress) progress(s.baseline, 1, total);
  for (std::uint32_t cpr : o.wheel_counts_per_rev)
    for (double sigma : o.imu_angle_noise_rad) {
      const BoardImperfections b{.wheel_counts_per_rev = cpr,
                                 .joint_counts_per_rev = o.joint_counts_per_rev ? o.joint_counts_per_rev
                                                                                : cpr * o.joint_factor,
                                 .imu_angle_noise_rad = sigma,
                                 .imu_rate_noise_rad_s = sigma * o.rate_noise_per_angle,
                                 .supply_v = o.supply_v};
      SensorCell c = run_sensor_cell(model, law, success, strip, b, o);
      c.ratio = s.baseline.caught ? double(c.caught) / s.baseline.caught : 0.0;
      s.cells.push_back(c);
      if (progress) progress(s.cells.back(), 1 + int(s.cells.size()), total);
    }
  return s;
}

}  // namespace segway::hw
