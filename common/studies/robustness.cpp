#include "studies/robustness.h"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <stdexcept>

#include "analysis/linearization.h"
#include "control/law_factory.h"
#include "model/paper_scenarios.h"
#include "sim/sampled_loop.h"
#include "studies/parallel.h"

namespace segway {

CornerResult study_plant_under_law(const SegwayParams& params, const ControlLaw& law, const RobustnessOptions& o,
                                   const ControllabilityRegion& grid_region) {
  CornerResult r;
  r.plant = params;
  const SegwayModel plant(params);
  const ControllabilityAnalysis ca = analyze_controllability(plant);
  r.unstable_count = ca.unstable_count;
  const LinearModel lin = linearize(plant);
  const Eigen::Matrix<double, 1, 6> K = linear_gain(law);
  r.closed_loop_max_real = (lin.A - lin.B * K).eigenvalues().real().maxCoeff();

  // The saturated Fig. 4 catch on the nonlinear plant, as the loop runs it (ZOH at the period).
  Simulator sim(plant, {.rtol = 1e-8, .atol = 1e-10});
  sim.reset(0.0, fig4_initial_state());
  const long steps = std::lround(o.duration / o.period);
  double max_phi1 = 0;
  bool fell = false;
  const StepStatus st = run_sampled_loop(sim, law, o.period, steps, true, [&](const LoopSample& s) {
    max_phi1 = std::max(max_phi1, std::abs(s.x[kPhi1]));
    fell = fell || fallen(s.x);
  });
  const Vector6& xf = sim.state();
  r.solver_failure = st != StepStatus::kOk;
  r.fell = fell;
  r.final_phi1_deg = xf[kPhi1] * kDegPerRad;
  r.final_phi2_deg = xf[kPhi2] * kDegPerRad;
  r.max_abs_phi1_deg = max_phi1 * kDegPerRad;
  r.upright = !fell && !r.solver_failure && std::abs(r.final_phi1_deg) < o.upright_deg &&
              std::abs(r.final_phi2_deg) < o.upright_deg;

  if (o.basin) {
    try {
      r.basin_points = compute_basin(plant, law, grid_region, o.grid).success;
    } catch (const std::domain_error&) {  // no certified neighbourhood: the loop is not stable there
      r.basin_points = 0;
    }
  }
  return r;
}

RobustnessStudy study_mismatch_box(const SegwayModel& model, const ControlLaw& law, const RobustnessOptions& o,
                                   const std::vector<BoxParameter>& parameters, const Progress& progress) {
  if (!(o.fraction > 0 && o.fraction < 1)) throw std::invalid_argument("robustness: the box's fraction must be in (0, 1)");
  if (parameters.empty() || parameters.size() > 16)
    throw std::invalid_argument("robustness: between 1 and 16 parameters in the box");
  const ControllabilityAnalysis nominal_ca = analyze_controllability(model);
  if (!nominal_ca.region) throw std::invalid_argument("robustness: the model itself: " + nominal_ca.region_reason);
  const ControllabilityRegion& region = *nominal_ca.region;
  // The corners on grid.threads threads, each corner's basin on one (the law is const and
  // thread-safe: the controller's own contract).
  RobustnessOptions one = o;
  one.grid.threads = 1;
  RobustnessStudy study;
  study.nominal = study_plant_under_law(model.params(), law, one, region);
  study.nominal.index = -1;
  const int n = 1 << parameters.size();
  study.corners.resize(n);
  std::mutex progress_mutex;
  parallel_for(
      n, o.grid.threads, [] { return 0; },
      [&](int c, int) {
        CornerResult r = study_plant_under_law(box_corner(model.params(), parameters, o.fraction, c), law, one, region);
        r.index = c;
        if (o.basin && study.nominal.basin_points > 0) r.basin_ratio = double(r.basin_points) / study.nominal.basin_points;
        study.corners[c] = std::move(r);
      },
      [&](int done, bool) {
        if (!progress) return;
        std::lock_guard<std::mutex> lock(progress_mutex);
        progress(done, n);
      });
  auto worst = [&](auto key) {
    std::size_t w = 0;
    for (std::size_t i = 1; i < study.corners.size(); ++i)
      if (key(study.corners[i]) > key(study.corners[w])) w = i;
    return w;
  };
  study.worst_closed_loop = worst([](const CornerResult& r) { return r.closed_loop_max_real; });
  study.worst_basin = worst([](const CornerResult& r) { return -r.basin_ratio; });
  study.worst_final_tilt = worst([](const CornerResult& r) {
    return r.fell ? INFINITY : std::max(std::abs(r.final_phi1_deg), std::abs(r.final_phi2_deg));
  });
  return study;
}

}  // namespace segway
