#pragma once
/// @file
/// Steady motions of the segway: the wheel rolling at a constant rate with both links upright
/// (φ1 = φ2 = 0, ω1 = ω2 = 0, ω0 = ω0*). The model (7) is cyclic in φ0 and depends on ω0 only
/// through the motor torque L = c_u·u − c_v(ω1 − ω0), so a steady motion needs L = 0: the
/// constant voltage u* = −c_v·ω0*/c_u. The deviation x̃ = x − x*(t) from it obeys exactly the
/// model at rest with the voltage ũ = u − u*: the segway at speed is the segway at rest whose
/// voltage bound is [−u0 − u*, u0 − u*] (docs/controllers.md, "Steady motions").

#include "model/segway_model.h"

namespace segway {

struct SteadyMotion {
  double speed = 0;         ///< forward speed of the wheel centre, ẋ_O = −R·ω0 [m/s]
  double wheel_rate = 0;    ///< ω0* = −speed/R [rad/s]
  double bias_voltage = 0;  ///< u* = −c_v·ω0*/c_u [V]: cancels the back-EMF, so L = 0

  /// The steady motion's state when its wheel is at phi0: (φ0, 0, 0, ω0*, 0, 0).
  Vector6 state(double phi0 = 0.0) const {
    Vector6 x = Vector6::Zero();
    x[kPhi0] = phi0;
    x[kOmega0] = wheel_rate;
    return x;
  }
};

/// The steady motion at `speed` [m/s] (any sign; |speed| ≥ max_steady_speed() cannot be held).
/// @throws std::invalid_argument on a non-finite speed.
SteadyMotion steady_motion(const SegwayParams& p, double speed);

/// The speed at which u* reaches the bound: u0·c_u·R/c_v [m/s] (infinite without back-EMF).
/// No faster steady motion can be held upright: the unstable mode has no voltage left.
double max_steady_speed(const SegwayParams& p);

}  // namespace segway
