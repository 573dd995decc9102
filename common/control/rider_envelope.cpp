#include "control/rider_envelope.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "control/rider.h"

namespace segway {

RiderEnvelope::RiderEnvelope(const SegwayParams& nominal, const RiderSpec& spec, const RecoveryTest& test,
                             double uncertainty)
    : grid_(rider_grid(spec)) {
  envelopes_.reserve(grid_.size());
  for (const double m2 : grid_) {
    SegwayParams p = nominal;
    p.m2 = m2;
    const SegwayModel model(p);
    const ControllabilityAnalysis a = analyze_controllability(model);
    if (!a.region)
      throw std::invalid_argument("rider envelope: no null-controllable region for a rider of " + std::to_string(m2) +
                                  " kg (" + a.region_reason + ")");
    envelopes_.emplace_back(model, *a.region, test, uncertainty);
  }
}

std::size_t RiderEnvelope::nearest(double m2) const noexcept {
  std::size_t best = 0;
  if (!std::isfinite(m2)) return best;
  for (std::size_t i = 1; i < grid_.size(); ++i)
    if (std::abs(grid_[i] - m2) < std::abs(grid_[best] - m2)) best = i;
  return best;
}

}  // namespace segway
