#pragma once
/// @file
/// The supervisor's envelope for the rider the controller in command estimates (controller.
/// rider.online; docs/controllers.md, "The rider online"). The configured rider's region says
/// nothing true of another rider: at 120 kg the machine has two unstable modes and a limit
/// angle of 10.3° where the 50 kg rider's strip reaches 28°, so a state well inside the
/// configured strip may already be lost. Here each rider of the schedule's grid has its own
/// region and recovery models (that rider and the corners of supervisor.model_uncertainty
/// around it, analysis/envelope.h); the supervisor judges a state against the grid's rider
/// nearest the estimate.

#include <cstddef>
#include <vector>

#include "analysis/controllability.h"
#include "analysis/envelope.h"
#include "control/controller_spec.h"
#include "model/segway_model.h"

namespace segway {

class RiderEnvelope {
 public:
  /// The grid is the schedule's (rider_grid(spec)), the rest of the model `nominal`.
  /// @throws std::invalid_argument on a rider range out of range, or a rider of the grid
  /// without a null-controllable region (more than two unstable modes, or uncontrollable).
  RiderEnvelope(const SegwayParams& nominal, const RiderSpec& spec, const RecoveryTest& test, double uncertainty);

  /// The grid's rider nearest m2 (its index; beyond the range, its end).
  std::size_t nearest(double m2) const noexcept;
  /// The margin of x against the region of the grid's rider nearest m2.
  double margin(const Vector6& x, double m2) const noexcept { return envelopes_[nearest(m2)].region().margin(x); }
  /// Whether full voltage brings x back inside that rider's region on any of its models.
  /// Allocation-free, of bounded time.
  bool recovers(const Vector6& x, double m2) const noexcept { return envelopes_[nearest(m2)].recovers(x); }

  const std::vector<double>& grid() const noexcept { return grid_; }
  const RecoveryEnvelope& envelope(std::size_t i) const noexcept { return envelopes_[i]; }

 private:
  std::vector<double> grid_;
  std::vector<RecoveryEnvelope> envelopes_;  ///< one per rider of the grid
};

}  // namespace segway
