#pragma once
/// @file
/// The state stream's header of a PlantState sample (state_stream.h): for the readers that
/// link the topic types (segway::idl).

#include <cmath>

#include "loop/state_stream.h"
#include "segway.h"

namespace segway::loop {

inline StateHeader state_header(const msg::PlantState& s) noexcept {
  bool finite = true;
  for (int i = 0; i < 3; ++i) finite = finite && std::isfinite(s.phi()[i]) && std::isfinite(s.omega()[i]);
  return {s.plant_epoch(), s.seq(), finite, (s.status_flags() & msg::STATE_BACKEND_FAULT) != 0};
}

}  // namespace segway::loop
