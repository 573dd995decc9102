#pragma once
/// @file
/// The simulated plant: the nonlinear model (7) integrated by CVODE (common/sim).

#include "plant_backend.h"
#include "sim/simulator.h"

namespace segway::plant {

class SimulatedPlant final : public PlantBackend {
 public:
  SimulatedPlant(const SegwayModel& model, const SimulatorOptions& options) : sim_(model, options) {}
  BackendStatus start(const Vector6& x0) override {
    sim_.reset(0.0, x0);
    return BackendStatus::kOk;
  }
  BackendStatus read(Measurement& m) override {
    m.t = sim_.time();
    m.x = sim_.state();
    return BackendStatus::kOk;
  }
  BackendStatus write(double u, double duration) override {
    if (duration <= 0) return BackendStatus::kOk;
    return sim_.step(u, duration) == StepStatus::kOk ? BackendStatus::kOk : BackendStatus::kFault;
  }
  bool simulated() const override { return true; }

 private:
  Simulator sim_;
};

}  // namespace segway::plant
