#pragma once
/// @file
/// One plant of the spring and rider studies: its null-controllable region, the nonlinear
/// domain's inner estimate and every law's basin on one grid, as shares of both.

#include <cmath>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "control/controller_spec.h"
#include "studies/basin.h"
#include "studies/domain_search.h"

namespace segway {

/// One law's basin on a plant of a study, or its refusal (a law that cannot be designed for
/// the plant, e.g. maxdoa with two unstable modes): never a number then.
struct StudyRow {
  std::string law;
  bool refused = false;
  std::string why;
  int basin_points = 0;
  double coverage_region = NAN, coverage_domain = NAN;
  /// The latest time at which a point of the basin entered the success set [s]: what the
  /// horizon has to cover (NAN with no basin).
  double slowest_catch = NAN;
};

/// The region, the nonlinear domain and every law's basin on one plant's grid.
struct PlantStudy {
  ControllabilityRegion region;
  BasinGrid grid;
  DomainMap domain;
  std::vector<StudyRow> rows;
};

/// The grid a study uses on a plant, from the plant's region (its window follows the region).
using GridOf = std::function<BasinGrid(const ControllabilityRegion&)>;

/// `base` designs the domain search's finishers; `laws` are the laws compared (name, spec).
PlantStudy study_plant(const SegwayModel& model, const ControllerSpec& base, const GridOf& grid_of,
                       const std::vector<std::pair<std::string, ControllerSpec>>& laws, const LeftOut& left_out = {});

}  // namespace segway
