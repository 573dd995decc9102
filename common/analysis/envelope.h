#pragma once
/// @file
/// The supervisor's nonlinear envelope. The strip |e·q| < u0β/λ1 (or, with two unstable
/// modes, the null-controllable region) is exact for the
/// linearisation only: near its edge the nonlinear plant is pushed a few per cent beyond it
/// on the way back, and some states beyond it are recoverable (docs/controllers.md). A state
/// outside the strip is therefore judged by the nonlinear model itself: does the largest
/// restoring action, u = −u0·sign(e·q), bring the margin back below `target` before a link
/// passes `fall_angle`? This is the bang phase of the domain search (compute_domain).

#include <vector>

#include "analysis/controllability.h"
#include "model/segway_model.h"

namespace segway {

struct RecoveryTest {
  double horizon = 1.0;      ///< how long the full voltage may take [s]
  double step = 0.002;       ///< RK4 step [s]
  double target = 0.95;       ///< margin to reach
  double fall_angle = kFallAngle;  ///< |φ1| or |φ2| beyond this is a fall [rad]
};

/// True when, on the nonlinear model, u = −u0·sign(e·x) held from x brings the margin below
/// test.target within test.horizon without a fall. Fixed-step RK4: allocation-free and of
/// bounded time (horizon/step steps), so a monitoring loop may call it.
bool recovers_under_full_voltage(const SegwayModel& model, const ControllabilityStrip& strip, const Vector6& x,
                                 const RecoveryTest& test = {}) noexcept;

/// The same against the null-controllable region of one or two unstable modes: the voltage is
/// the region's steepest, u = −u0·sign(∇gauge·b), re-chosen every step from the state reached
/// (it switches where the linear extremal does, so it can drive the second mode home too; with
/// one mode it is the strip's constant bang, since the margin is below target before e·x can
/// change sign). Allocation-free on a region without an offset (absolute states).
bool recovers_under_full_voltage(const SegwayModel& model, const ControllabilityRegion& region, const Vector6& x,
                                 const RecoveryTest& test = {}) noexcept;

/// The test against a plant that is not exactly its model: the model first, then the plants at
/// the corners of ±`uncertainty` on c_u, c_v, m2 and l (the motor, the rider and the first link:
/// the parameters that decide what full voltage can do), and recoverable when any recovers.
/// With 0 it is the model alone. Under mismatch the model alone stops recovering trajectories
/// of the plant (tests/unit/test_maxdoa.cpp, Envelope.UnderMismatch...): a plant whose motor
/// is 5 % stronger catches what the model's cannot. The models are built at construction;
/// recovers() is allocation-free and of bounded time (at most 17 tests).
class RecoveryEnvelope {
 public:
  RecoveryEnvelope(const SegwayModel& model, ControllabilityRegion region, RecoveryTest test, double uncertainty);
  bool recovers(const Vector6& x) const noexcept;
  const ControllabilityRegion& region() const noexcept { return region_; }
  std::size_t models() const noexcept { return models_.size(); }

 private:
  ControllabilityRegion region_;
  RecoveryTest test_;
  std::vector<SegwayModel> models_;  ///< the model first
};

}  // namespace segway
