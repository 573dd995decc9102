#pragma once
/// @file
/// What happens to the simulated plant during a run, beside the voltage: `--scenario`.
///
///   rider:t=4,m2=80   at plant time 4 s the upper link (the rider) becomes 80 kg: a rider
///                     who steps on, or off. The state is continuous across the step (the
///                     angles and rates stay; the rider arrives with the machine's motion).
///   push:t=3,torque=40,ms=100[,link=2]
///                     a push on the pendulum: from plant time 3 s, for 100 ms, a torque of
///                     40 N·m on the upper link (link=1: the lower) about its joint, from the
///                     world (a generalised force on φ2, or φ1; positive counter-clockwise,
///                     as the angles). Up to 16 scheduled pushes.
///   push:torque=40,ms=100[,link=2]
///                     the same push each time the plant receives SIGUSR1 (from the period
///                     after it; a signal during a push starts it again): for an orchestrator
///                     that injects faults at moments of its own (tools/dev/soak.sh).
///
/// Several items are joined with ';' ("rider:t=4,m2=80;push:t=6,torque=-30,ms=50"); at most one
/// rider step and one signalled push.
/// Parsed and checked before anything runs (a bad one is a usage error naming what is wrong);
/// applied on the loop thread without allocating (everything is built beforehand).

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "model/segway_params.h"

namespace segway::plant {

struct RiderStep {
  double t = 0;        ///< plant time of the step [s]
  double m2 = 0;       ///< the upper link's mass from then on [kg]
};

struct Push {
  double t = 0;          ///< plant time it starts [s] (unused for the signalled push)
  double torque = 0;     ///< [N·m], counter-clockwise positive
  double duration = 0;   ///< [s]
  int link = 2;          ///< 1: the lower link, 2: the upper (the rider)
};
inline constexpr std::size_t kMaxScheduledPushes = 16;

struct PlantScenario {
  std::optional<RiderStep> rider;
  std::vector<Push> pushes;          ///< scheduled, by start time
  std::optional<Push> signal_push;   ///< applied on each SIGUSR1
  std::string text;    ///< as given, for the summary
};

/// Parses a --scenario value. @throws std::invalid_argument naming what is wrong.
PlantScenario parse_scenario(const std::string& text);

/// The plant's parameters after the rider step (for the second model). @throws
/// std::invalid_argument when the model refuses them (as SegwayModel does).
SegwayParams after_rider_step(const SegwayParams& before, const RiderStep& step);

}  // namespace segway::plant
