#include "studies/tune.h"

#include <stdexcept>

#include "control/law_factory.h"

namespace segway {

std::vector<ControllerSpec> tuning_candidates(const ControllerSpec& base) {
  std::vector<ControllerSpec> out;
  ControllerSpec s = base;
  s.saturate = true;
  if (s.law == "pole_placement") {
    s.pole_placement.poles.clear();
    for (double l = 0.5; l <= 4.0 + 1e-9; l += 0.25) {
      s.pole_placement.lambda0 = l;
      out.push_back(s);
    }
  } else if (s.law == "lqr") {
    for (double angle : {1.0, 10.0, 100.0, 1000.0})
      for (double rate : {0.1, 1.0, 10.0})
        for (double r : {1e-4, 1e-3, 1e-2, 1e-1, 1.0}) {
          s.lqr.q = {1.0, angle, angle, rate, rate, rate};
          s.lqr.r = r;
          out.push_back(s);
        }
  } else {
    for (double a : {2.0, 3.0, 4.0, 6.0, 8.0, 12.0})
      for (double e : {0.3, 0.6, 1.0})
        for (double d : {0.1, 0.25, 0.4}) {
          s.maxdoa = {.unstable_rate = a, .wheel_rate = e, .wheel_authority = d};
          out.push_back(s);
        }
  }
  return out;
}

double candidate_coverage(const SegwayModel& model, const ControllerSpec& spec, const ControllabilityRegion& region,
                          const BasinGrid& g) {
  try {
    return compute_basin(model, *make_control_law(model, spec), region, g).coverage();
  } catch (const std::domain_error&) {
    return -1;
  }
}

TuneResult tune_law(const SegwayModel& model, const ControllerSpec& configured, const ControllabilityRegion& region,
                    const BasinGrid& g, const TuneProgress& progress) {
  auto candidates = tuning_candidates(configured);
  // The configured parameters go first, so that a tie keeps them.
  candidates.insert(candidates.begin(), configured);
  candidates.front().saturate = true;
  TuneResult r{.best = configured, .coverage = -1, .candidates = int(candidates.size())};
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const double coverage = candidate_coverage(model, candidates[i], region, g);
    if (coverage > r.coverage) {
      r.coverage = coverage;
      r.best = candidates[i];
    }
    if (progress) progress(int(i + 1), int(candidates.size()), r);
  }
  return r;
}

}  // namespace segway
