#pragma once
/// @file
/// The basin of attraction of the bounded-voltage closed loop in the (φ1, ω1) plane,
/// compared with the controllability strip (Fig. 2).

#include <cstdint>
#include <functional>
#include <vector>

#include "analysis/controllability.h"
#include "control/control_law.h"
#include "sim/simulator.h"

namespace segway {

/// A neighbourhood of upright from which convergence is certain:
/// @f[ \Omega_c = \{ q : q^T P q \le c \} @f], P from (A − BK)ᵀP + P(A − BK) = −I.
/// c starts as the largest level on which (i) |K·q| ≤ u0, so the saturation is inactive,
/// and (ii) |φ1|, |φ2| ≤ angle_limit; it is then halved until the *nonlinear* V' < 0 at
/// every sampled point of the level sets c·s, s ∈ {1, 1/2, 1/4, …, 1/1024} (so V decreases
/// throughout Ω_c, not only on its boundary, and trajectories in Ω_c converge).
struct SuccessSet {
  Matrix6 P;
  double level = 0;
  template <class Derived>
  bool contains(const Eigen::MatrixBase<Derived>& q) const { return q.dot(P * q) <= level; }
};

/// @throws std::domain_error when A − BK is not Hurwitz, or when no level passes the check.
SuccessSet make_success_set(const SegwayModel& model, const LinearStateFeedback& law, double angle_limit = 0.1);

/// Samples points of the level set qᵀPq = fraction·level and returns the largest nonlinear
/// V'/V found there (negative: V decreases everywhere sampled). Deterministic sampling.
double certify_success_set(const SegwayModel& model, const LinearStateFeedback& law, const SuccessSet& set,
                           int samples = 20000, double fraction = 1.0);

struct BasinGrid {
  double phi1_min, phi1_max;      ///< [rad]
  double omega1_min, omega1_max;  ///< [rad/s]
  int n_phi1 = 101, n_omega1 = 101;
  double horizon = 20.0;          ///< [s]
  double fall_angle = 1.5707963267948966;  ///< |φ1| or |φ2| beyond this is a fall [rad]
  int threads = 2;
};

enum class BasinResult : std::uint8_t { kSuccess, kFell, kTimeout, kSolverFailure };

struct BasinPoint {
  double phi1, omega1;
  bool inside_strip;
  BasinResult result;
};

struct BasinMap {
  std::vector<BasinPoint> points;  ///< row-major: ω1 outer, φ1 inner
  SuccessSet success_set;          ///< the certified neighbourhood that counted as success
  int inside_strip = 0;
  int inside_and_success = 0;
  int success = 0;
  /// Fraction of the grid points inside the strip that succeed.
  double coverage() const { return inside_strip ? double(inside_and_success) / inside_strip : 0.0; }
};

/// Classifies every grid point (other states zero) by simulating the nonlinear closed loop
/// with the law as given (saturated or not). Runs on grid.threads threads.
/// @param progress  called now and then with (points done, total); may be empty.
BasinMap compute_basin(const SegwayModel& model, const LinearStateFeedback& law, const ControllabilityStrip& strip,
                       const BasinGrid& grid, const SimulatorOptions& sim_options = {.rtol = 1e-7, .atol = 1e-9},
                       const std::function<void(int, int)>& progress = {});

}  // namespace segway
