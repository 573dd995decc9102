#pragma once
/// @file
/// What happens to the simulated plant during a run, beside the voltage: `--scenario`.
///
///   rider:t=4,m2=80   at plant time 4 s the upper link (the rider) becomes 80 kg: a rider
///                     who steps on, or off. The state is continuous across the step (the
///                     angles and rates stay; the rider arrives with the machine's motion).
///
/// Parsed and checked before anything runs (a bad one is a usage error naming what is wrong);
/// applied on the loop thread without allocating (everything is built beforehand).

#include <optional>
#include <string>

#include "model/segway_params.h"

namespace segway::plant {

struct RiderStep {
  double t = 0;        ///< plant time of the step [s]
  double m2 = 0;       ///< the upper link's mass from then on [kg]
};

struct PlantScenario {
  std::optional<RiderStep> rider;
  std::string text;    ///< as given, for the summary
};

/// Parses a --scenario value. @throws std::invalid_argument naming what is wrong.
PlantScenario parse_scenario(const std::string& text);

/// The plant's parameters after the rider step (for the second model). @throws
/// std::invalid_argument when the model refuses them (as SegwayModel does).
SegwayParams after_rider_step(const SegwayParams& before, const RiderStep& step);

}  // namespace segway::plant
