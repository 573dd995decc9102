#pragma once
/// @file
/// The supervisor's nonlinear envelope. The strip |e·q| < u0β/λ1 is exact for the
/// linearisation only: near its edge the nonlinear plant is pushed a few per cent beyond it
/// on the way back, and some states beyond it are recoverable (docs/controllers.md). A state
/// outside the strip is therefore judged by the nonlinear model itself: does the largest
/// restoring action, u = −u0·sign(e·q), bring the margin back below `target` before a link
/// passes `fall_angle`? This is the bang phase of the domain search (compute_domain).

#include "analysis/controllability.h"
#include "model/segway_model.h"

namespace segway {

struct RecoveryTest {
  double horizon = 1.0;      ///< how long the full voltage may take [s]
  double step = 0.002;       ///< RK4 step [s]
  double target = 0.95;       ///< margin to reach
  double fall_angle = 1.5707963267948966;  ///< |φ1| or |φ2| beyond this is a fall [rad]
};

/// True when, on the nonlinear model, u = −u0·sign(e·x) held from x brings the margin below
/// test.target within test.horizon without a fall. Fixed-step RK4: allocation-free and of
/// bounded time (horizon/step steps), so a monitoring loop may call it.
bool recovers_under_full_voltage(const SegwayModel& model, const ControllabilityStrip& strip, const Vector6& x,
                                 const RecoveryTest& test = {}) noexcept;

}  // namespace segway
