#include "control/rider_envelope.h"

#include <algorithm>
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
  if (!std::isfinite(m2)) return 0;
  return std::size_t(std::ranges::min_element(grid_, {}, [&](double g) { return std::abs(g - m2); }) - grid_.begin());
}

}  // namespace segway
