#pragma once
/// @file
/// The nonlinear domain as the analysis commands compute it: the laws that finish the domain
/// search (maxdoa, LQR and pole placement at −2, those that can be designed for the plant), the
/// law a study runs at a steady motion, and the domain on a grid with them.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "control/controller_spec.h"
#include "model/steady_motion.h"
#include "studies/basin.h"

namespace segway {

/// The null-controllable region (one or two unstable modes), or std::runtime_error naming why
/// there is none (three or more unstable modes, an uncontrollable one).
ControllabilityRegion region_or_throw(const SegwayModel& model);

/// spec's law (saturated) at rest; at speed, the same law built unsaturated and tracking the
/// steady motion on its deviations (control/drive.h), as the controller runs it.
std::unique_ptr<ControlLaw> tracking_law(const SegwayModel& model, ControllerSpec spec, const SteadyMotion& motion);

/// Told of a finishing law that cannot be designed for the plant (its name, why).
using LeftOut = std::function<void(const std::string& law, const std::string& why)>;

/// The finishing laws of the domain search, at the steady motion (rest by default); throws
/// std::runtime_error when none can be designed.
std::vector<std::unique_ptr<ControlLaw>> domain_finishers(const SegwayModel& model, const ControllerSpec& base,
                                                          const SteadyMotion& motion = {}, const LeftOut& left_out = {});

/// The nonlinear domain's inner estimate on grid `g` with those finishers.
DomainMap compute_domain_for(const SegwayModel& model, const ControllerSpec& base, const ControllabilityRegion& region,
                             const BasinGrid& g, const Progress& progress, const SteadyMotion& motion = {},
                             const LeftOut& left_out = {});

}  // namespace segway
