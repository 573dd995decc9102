#pragma once
/// @file
/// Builds the configured control law from the model (shared by the controller service, the
/// analysis tool and the tests, so they all run the same law).

#include <complex>
#include <vector>

#include "analysis/linearization.h"
#include "control/control_law.h"
#include "control/pole_placement.h"

namespace segway {

/// Pole placement at the given poles, or all at −λ0 when poles is empty.
inline LinearStateFeedback make_pole_placement(const SegwayModel& model, double lambda0,
                                               const std::vector<std::complex<double>>& poles, bool saturate) {
  const LinearModel lin = linearize(model);
  const Eigen::Matrix<double, 1, 6> K =
      poles.empty() ? place_poles_at(lin, lambda0)
                    : place_poles(lin, Eigen::Map<const Eigen::VectorXcd>(poles.data(), Eigen::Index(poles.size())));
  return LinearStateFeedback(K, model.params().motor.u0, saturate);
}

}  // namespace segway
