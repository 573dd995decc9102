#pragma once
/// @file
/// The basin of attraction of the bounded-voltage closed loop in the (φ1, ω1) plane (Fig. 2),
/// for any ControlLaw, and the nonlinear controllability domain: the states from which some
/// admissible voltage |u| ≤ u0 brings the pendulum upright.

#include <cstdint>
#include <functional>
#include <vector>

#include "analysis/controllability.h"
#include "control/control_law.h"
#include "sim/simulator.h"

namespace segway {

/// Limits that define "upright, at rest, the wheel back": the certified set must lie inside them.
struct SuccessLimits {
  double angle = 0.1;   ///< |φ1|, |φ2| ≤ this throughout the set [rad]
  double wheel = 0.05;  ///< |φ0| ≤ this throughout the set [rad]
};

/// A neighbourhood of upright from which convergence is certain, for a law that is linear
/// near upright with gain K = −∂u/∂q (taken from the law itself by central differences):
/// @f[ \Omega_c = \{ q : q^T P q \le c \} @f], P from (A − BK)ᵀP + P(A − BK) = −I.
/// c starts as the largest level on which |K·q| ≤ u0 and the limits hold; it is then halved
/// until the *nonlinear* V' < 0 — the real model and the real law, saturations included — at
/// every sampled point of the level sets c·s, s ∈ {1, 1/2, 1/4, …, 1/1024}. Since Ω_c is
/// inside the limits and V decreases in it, a trajectory that enters Ω_c stays upright with
/// the wheel within the limit and converges.
struct SuccessSet {
  Matrix6 P;
  double level = 0;
  template <class Derived>
  bool contains(const Eigen::MatrixBase<Derived>& q) const { return q.dot(P * q) <= level; }
};

/// @throws std::domain_error when the law's linearisation is not Hurwitz, or when no level passes.
SuccessSet make_success_set(const SegwayModel& model, const ControlLaw& law, const SuccessLimits& limits = {});

/// Samples points of the level set qᵀPq = fraction·level and returns the largest nonlinear
/// V'/V found there (negative: V decreases everywhere sampled). Deterministic sampling.
double certify_success_set(const SegwayModel& model, const ControlLaw& law, const SuccessSet& set,
                           int samples = 20000, double fraction = 1.0);

enum class BasinResult : std::uint8_t { kSuccess, kFell, kTimeout, kSolverFailure };

struct BasinPoint {
  double phi1, omega1;
  bool inside_strip;  ///< inside the linear null-controllable region (the strip for one mode)
  BasinResult result;
  double time = 0;  ///< when the run ended: entering the success set, a fall, or the horizon [s]
};

struct BasinGrid {
  double phi1_min, phi1_max;      ///< [rad]
  double omega1_min, omega1_max;  ///< [rad/s]
  int n_phi1 = 101, n_omega1 = 101;
  double horizon = 20.0;          ///< [s]
  double fall_angle = kFallAngle;  ///< |φ1| or |φ2| beyond this is a fall [rad]
  int threads = 2;

  /// ±scale·φ1⁰ × ±scale·ω1⁰ around upright, from the null-controllable region's limit angle
  /// and rate (one or two modes; a strip converts): the and the paper's window is scale 1.5.
  static BasinGrid around(const ControllabilityRegion& region, int n_phi1, int n_omega1, double scale = 1.5);

  /// Grid point idx, row-major (ω1 outer, φ1 inner): its φ1 and ω1, not inside, kTimeout.
  BasinPoint point(int idx) const;
  /// The area of one grid cell [rad²/s].
  double cell() const { return (phi1_max - phi1_min) / (n_phi1 - 1) * (omega1_max - omega1_min) / (n_omega1 - 1); }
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

/// The start state of a grid point: (0, φ1, 0, 0, ω1, 0).
Vector6 start_state(const BasinPoint& p);

using Progress = std::function<void(int done, int total)>;

/// Classifies every grid point (other states zero) by simulating the nonlinear closed loop
/// with the law as given (saturated or not): success when the run enters the certified set
/// before the horizon (so at the horizon it is upright, at rest to within the set, and the
/// wheel within SuccessLimits::wheel of φ0 = 0). Runs on grid.threads threads. The region is
/// the null-controllable region of one or two unstable modes (a strip converts).
/// @param progress  called now and then with (points done, total); may be empty.
BasinMap compute_basin(const SegwayModel& model, const ControlLaw& law, const ControllabilityRegion& region,
                       const BasinGrid& grid, const SimulatorOptions& sim_options = {.rtol = 1e-7, .atol = 1e-9},
                       const Progress& progress = {}, const SuccessLimits& limits = {});

/// One run of the basin test from x0 (for re-checking a point on its own).
BasinResult simulate_to_success(Simulator& sim, const ControlLaw& law, const SuccessSet& success, const Vector6& x0,
                                double horizon, double fall_angle, double* end_time = nullptr);

/// How the nonlinear domain is searched: from each point, a bang phase u = −u0·sign(e·q0)
/// (the largest admissible action on the unstable coordinate) for t_b ∈ {0, Δ, 2Δ, …, max},
/// then each finishing law in turn; the point is recoverable when any combination succeeds.
/// With two unstable modes the constant bang's sign is the one that lowers the region's gauge
/// at q0, and a third bang phase re-chooses the sign every Δ from the state reached,
/// u = −u0·sign(∇gauge·b): it switches when the linear extremal does, so it can drive the
/// second mode too (a constant bang pushes one mode home and the other away).
struct DomainSearch {
  double bang_step = 0.02;  ///< Δ [s]
  double bang_max = 1.0;    ///< [s]
  bool both_signs = true;   ///< also try the bang of the other sign
  bool steepest = true;     ///< two modes: also the switching bang u = −u0·sign(∇gauge·b)
};

struct DomainMap {
  std::vector<BasinPoint> points;  ///< result kSuccess = recoverable, else the last failure
  int inside_strip = 0, recoverable = 0, inside_and_recoverable = 0;
  /// The domain's area [rad²/s], from the grid cells.
  double area = 0;
};

/// Estimates the nonlinear controllability domain on the grid: an inner estimate, since
/// every point marked recoverable has an admissible voltage history that recovers it. The
/// region is the null-controllable region of one or two unstable modes (a strip converts).
DomainMap compute_domain(const SegwayModel& model, const std::vector<const ControlLaw*>& finishers,
                         const ControllabilityRegion& region, const BasinGrid& grid, const DomainSearch& search = {},
                         const SimulatorOptions& sim_options = {.rtol = 1e-7, .atol = 1e-9},
                         const Progress& progress = {}, const SuccessLimits& limits = {});

/// Coverage of a basin over a domain computed on the same grid: |basin ∩ domain| / |domain|.
double domain_coverage(const BasinMap& basin, const DomainMap& domain);

}  // namespace segway
