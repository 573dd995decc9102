#pragma once
/// @file
/// States the paper names, for tests, benchmarks and tools.

#include "model/segway_model.h"

namespace segway {

/// Fig. 4's initial state: φ0 = 0, φ1 = 12.7°, φ2 = −13.5°, φ0' = 6 1/s, φ1' = φ2' = 0.
inline Vector6 fig4_initial_state() {
  Vector6 x;
  x << 0.0, 12.7 * kRadPerDeg, -13.5 * kRadPerDeg, 6.0, 0.0, 0.0;
  return x;
}

}  // namespace segway
