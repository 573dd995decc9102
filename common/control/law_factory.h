#pragma once
/// @file
/// The one place a ControlLaw is built from a ControllerSpec, for the model it is given: the
/// controller service, the analysis tool, the tests and the benchmarks all call it, so what
/// is analysed is what runs.

#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "control/control_law.h"
#include "control/controller_spec.h"
#include "model/segway_model.h"

namespace segway {

/// The laws make_control_law() knows, in the order the docs list them.
std::span<const std::string_view> known_laws();

/// "pole" and "pole_placement" both name pole placement (the short form is the CLI's).
/// @throws std::invalid_argument naming the known laws when name is none of them.
std::string canonical_law_name(std::string_view name);

/// Builds spec.law for model. Every gain is derived from the model's linearisation.
/// @throws std::invalid_argument on an unknown law (the message names the known ones) or a bad
///         parameter; std::domain_error when the law cannot be designed for this plant.
std::unique_ptr<ControlLaw> make_control_law(const SegwayModel& model, const ControllerSpec& spec);

/// The paper's design as a spec: pole placement with all six poles at −λ0.
ControllerSpec pole_placement_spec(double lambda0, bool saturate = true);

/// The law's linearisation at upright, u ≈ −K q, by central differences (exact for the
/// laws here, which are linear near the origin).
Eigen::Matrix<double, 1, 6> linear_gain(const ControlLaw& law, double step = 1e-7);

/// One line saying what the law is, with its gains, for logs and summaries.
std::string describe_law(const SegwayModel& model, const ControllerSpec& spec);

}  // namespace segway
