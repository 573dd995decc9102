#pragma once
/// @file
/// The tuner: a law's own parameters searched on a grid for the largest basin coverage of the
/// null-controllable region on the plant (segway-analysis tune, and the spring study's tuned
/// pole placement).

#include <functional>
#include <vector>

#include "control/controller_spec.h"
#include "studies/basin.h"

namespace segway {

/// The candidates the tuner tries for one law: a grid over the law's own parameters.
std::vector<ControllerSpec> tuning_candidates(const ControllerSpec& base);

/// A candidate's basin coverage of the region, or −1 when it cannot be designed for this plant
/// or has no certified neighbourhood (then it is no candidate).
double candidate_coverage(const SegwayModel& model, const ControllerSpec& spec, const ControllabilityRegion& region,
                          const BasinGrid& g);

struct TuneResult {
  ControllerSpec best;     ///< the configured spec when nothing beats it (a tie keeps it)
  double coverage = -1;    ///< its coverage; −1: no candidate could be designed
  int candidates = 0;
};

/// Told after each candidate: how many are done, of how many, the best so far.
using TuneProgress = std::function<void(int done, int total, const TuneResult& best)>;

/// Tries `configured` (saturated) and then every tuning candidate of its law.
TuneResult tune_law(const SegwayModel& model, const ControllerSpec& configured, const ControllabilityRegion& region,
                    const BasinGrid& g, const TuneProgress& progress = {});

}  // namespace segway
