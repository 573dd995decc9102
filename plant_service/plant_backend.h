#pragma once
/// @file
/// The hardware boundary inside plant_service: the DDS side talks to a PlantBackend and never
/// knows whether it is the SUNDIALS simulation or a real machine. A hardware backend is one
/// new class implementing these three calls.

#include <cstdint>

#include "model/segway_model.h"

namespace segway::plant {

/// Result of a backend call on the loop path (no exceptions there).
enum class BackendStatus : std::uint8_t { kOk, kFault };

/// What the sensors say: plant time [s] and state (φ0, φ1, φ2, ω0, ω1, ω2).
struct Measurement {
  double t = 0;
  Vector6 x = Vector6::Zero();
};

class PlantBackend {
 public:
  virtual ~PlantBackend() = default;
  /// Before the loop: puts a simulation in its initial state; hardware checks it is ready.
  virtual BackendStatus start(const Vector6& x0) = 0;
  /// Samples the sensors.
  virtual BackendStatus read(Measurement& m) = 0;
  /// Applies voltage u (already within |u| ≤ u0) for `duration` seconds of plant time. A
  /// simulation integrates over it; hardware sets the voltage and returns (time passes by
  /// itself). Must not allocate or block for long.
  virtual BackendStatus write(double u, double duration) = 0;
  /// True when plant time is the simulation's own (lockstep is possible).
  virtual bool simulated() const = 0;
};

}  // namespace segway::plant
