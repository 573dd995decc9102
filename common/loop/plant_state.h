#pragma once
/// @file
/// The state stream's header of a PlantState sample (state_stream.h), and its state as the
/// models take it: for the readers that link the topic types (segway::idl).

#include <cmath>

#include "loop/state_stream.h"
#include "model/segway_model.h"
#include "segway.h"

namespace segway::loop {

inline StateHeader state_header(const msg::PlantState& s) noexcept {
  bool finite = true;
  for (int i = 0; i < 3; ++i) finite = finite && std::isfinite(s.phi()[i]) && std::isfinite(s.omega()[i]);
  return {s.plant_epoch(), s.seq(), finite, (s.status_flags() & msg::STATE_BACKEND_FAULT) != 0};
}

/// The sample's (φ0, φ1, φ2, ω0, ω1, ω2).
inline Vector6 state_vector(const msg::PlantState& s) noexcept {
  Vector6 x;
  for (int i = 0; i < 3; ++i) x[i] = s.phi()[i], x[3 + i] = s.omega()[i];
  return x;
}

}  // namespace segway::loop
