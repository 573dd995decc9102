#pragma once
/// @file
/// A box of relative errors on the model's parameters, and its corners: the plants a real
/// machine may be when its model is off by a fraction on each parameter. The robustness study
/// runs a law on every corner; the supervisor's envelope checks recovery on a few.

#include <vector>

#include "model/segway_params.h"

namespace segway {

/// A parameter of the box: its name as the docs print it and where it sits in SegwayParams.
struct BoxParameter {
  const char* name;
  double SegwayParams::*field = nullptr;      ///< a top-level field, or
  double MotorParams::*motor_field = nullptr;  ///< a field of the motor
  double& of(SegwayParams& p) const { return field ? p.*field : p.motor.*motor_field; }
};

/// m2, c0, b0, c_u, c_v, m1 and the first link's length l: the seven.
const std::vector<BoxParameter>& default_box_parameters();

/// Corner `corner` of the box around `nominal`: parameter k at (1 + fraction) × its value when
/// bit k of `corner` is set, else at (1 − fraction).
SegwayParams box_corner(const SegwayParams& nominal, const std::vector<BoxParameter>& parameters, double fraction,
                        int corner);

}  // namespace segway
