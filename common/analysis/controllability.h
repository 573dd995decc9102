#pragma once
/// @file
/// The controllability domain of the bounded-voltage system (Fig. 2) and the limit angle
/// φ1⁰ (Fig. 3).

#include <complex>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "analysis/linearization.h"
#include "analysis/null_controllable.h"
#include "model/steady_motion.h"

namespace segway {

struct ControllabilityRegion;

/// With one unstable eigenvalue λ1 and left eigenvector e (eᵀA = λ1 eᵀ), z = e·q obeys
/// z' = λ1 z + β u, β = e·B. |u| ≤ u0 can bring z back to 0 iff |z| < u0|β|/λ1: the strip
/// @f[ P = \{ q : |e \cdot q| < u_0 |\beta| / \lambda_1 \} @f]
struct ControllabilityStrip {
  double lambda1 = 0;       ///< the unstable eigenvalue [1/s]
  Eigen::VectorXd e;        ///< left eigenvector, |e| = 1, sign chosen so that β > 0
  double beta = 0;          ///< e·B [1/(V·s)] per unit of z
  double bound = 0;         ///< u0|β|/λ1, half-width of the strip in z
  double limit_angle = 0;   ///< φ1⁰: where the strip crosses the φ1 axis [rad]
  double limit_rate = 0;    ///< ω1⁰: where it crosses the ω1 axis [rad/s]

  /// |e·q| / bound: < 1 inside the strip, ≥ 1 where no admissible voltage can recover.
  template <class Derived>
  double margin(const Eigen::MatrixBase<Derived>& q) const { return std::abs(e.dot(q)) / bound; }

  /// ControllabilityRegion::from_strip(*this): a strip serves wherever a region is asked for.
  operator ControllabilityRegion() const;
};

/// The linear null-controllable region for one or two unstable modes: the states q from which
/// some |u| ≤ u0 brings the linearisation to 0. The stable and marginally stable modes (the
/// wheel's cyclic 0) never limit that, so it is a cylinder over the unstable modal coordinates
/// z = E q, E with orthonormal rows spanning the left invariant subspace of the unstable
/// eigenvalues (E A = Λ E, z' = Λ z + b u, b = E B):
/// - one mode: the strip |e·q| < u0|β|/λ1 (E = eᵀ), exactly ControllabilityStrip;
/// - two modes (real, or a complex pair): z in the bounded convex region NullControllableRegion2.
/// docs/controllers.md derives it.
struct ControllabilityRegion {
  int modes = 0;                                           ///< 1 or 2
  std::vector<std::complex<double>> unstable_eigenvalues;  ///< ascending real part
  Eigen::VectorXd e1, e2;   ///< the rows of E (e2 empty for one mode)
  double bound = 0;         ///< one mode: u0|β|/λ1, the strip's half-width in z
  std::optional<NullControllableRegion2> plane;  ///< two modes: the region of z
  double limit_angle = 0;   ///< the largest φ1 inside, the other states zero [rad]
  double limit_rate = 0;    ///< the largest ω1 inside, the other states zero [rad/s]
  /// The area of the region in the (φ1, ω1) plane, other states zero [rad²/s]: infinite for
  /// the strip (a band), area(C)/|det M| for two modes, M the 2×2 map (φ1, ω1) → z.
  double area_phi1_omega1 = std::numeric_limits<double>::infinity();

  /// The frame the states q are measured in: empty (or zero) for absolute states; the steady
  /// motion's state x* for deviations q = x − x* from it (seen_from()). The region itself is one
  /// set of absolute states: the model is exact in ω0 (model/steady_motion.h).
  Eigen::VectorXd offset;
  /// The steady motion's voltage u*: steepest_voltage() answers ũ = u − u* in that frame.
  double bias = 0;

  /// < 1 inside, 1 on the boundary, > 1 where no admissible voltage can recover: one mode
  /// |e·q|/bound (the strip's margin, bit for bit), two modes the gauge of z = E q.
  template <class Derived>
  double margin(const Eigen::MatrixBase<Derived>& q) const {
    if (offset.size()) return absolute_margin(q + offset);
    return absolute_margin(q);
  }
  /// The voltage that drives the margin down fastest: one mode −u0·sign(e·q) (−u0 at e·q = 0,
  /// as the domain search has it), two modes −u0·sign(∇gauge·b). Seen from a steady motion,
  /// the same voltage less u*.
  template <class Derived>
  double steepest_voltage(const Eigen::MatrixBase<Derived>& q, double u0) const {
    if (offset.size()) return absolute_steepest(q + offset, u0) - bias;
    return absolute_steepest(q, u0);
  }

  /// The strip as a region (e1 = e, bound = the strip's): every margin is the strip's.
  static ControllabilityRegion from_strip(const ControllabilityStrip& strip);

  /// The same region seen from the steady motion m (6-state segway only): margins of the
  /// deviations x − x*, voltages as ũ = u − u*. Its limit_angle is the narrow side's.
  ControllabilityRegion seen_from(const SteadyMotion& m) const;

 private:
  template <class Derived>
  double absolute_margin(const Eigen::MatrixBase<Derived>& q) const {
    if (modes == 1) return std::abs(e1.dot(q)) / bound;
    return plane->gauge(Eigen::Vector2d(e1.dot(q), e2.dot(q)));
  }
  template <class Derived>
  double absolute_steepest(const Eigen::MatrixBase<Derived>& q, double u0) const {
    if (modes == 1) return e1.dot(q) >= 0 ? -u0 : u0;
    return plane->steepest_input(Eigen::Vector2d(e1.dot(q), e2.dot(q)));
  }
};

/// The limit angle on each side of a region seen from a steady motion: the deflections φ1 > 0
/// and φ1 < 0 (the other deviations zero) where its margin reaches 1. At rest both are
/// limit_angle; at speed one side narrows linearly with |u*| (one mode: (u0 − |u*|)/u0·φ1⁰)
/// and the other widens, up to where the steady motion itself leaves the region (margin ≥ 1 at
/// x*: both 0).
struct SidedLimitAngles {
  double positive = 0;  ///< the largest φ1 > 0 inside [rad]
  double negative = 0;  ///< the largest |φ1|, φ1 < 0, inside [rad]
  double narrow() const { return positive < negative ? positive : negative; }
  double wide() const { return positive > negative ? positive : negative; }
};
/// @param region  a region seen_from() a steady motion (or absolute: at rest).
SidedLimitAngles sided_limit_angles(const ControllabilityRegion& region);

/// The fastest steady motion at which the narrow side's limit angle is still ≥ min_angle [rad],
/// by bisection on [0, max_steady_speed): the speed envelope's base (control/drive.h). 0 when
/// even the region at rest is narrower than min_angle.
double speed_for_limit_angle(const ControllabilityRegion& region, const SegwayParams& p, double min_angle);

/// The spectrum, the strip when it has exactly one unstable eigenvalue, and the null-controllable
/// region when it has one or two.
struct ControllabilityAnalysis {
  Eigen::VectorXcd eigenvalues;               ///< all eigenvalues of A
  int unstable_count = 0;                     ///< eigenvalues with Re λ > tolerance
  std::optional<ControllabilityStrip> strip;  ///< present iff unstable_count == 1 and λ1 real
  std::string reason;                         ///< why strip is absent, empty otherwise
  std::optional<ControllabilityRegion> region;  ///< present iff 1 or 2 unstable modes, all controllable
  std::string region_reason;                    ///< why region is absent (names the count or the mode), empty otherwise
};

/// Counts unstable eigenvalues (Re λ > max(tolerance, 1e-10‖A‖)); builds the strip when there is
/// exactly one, and the null-controllable region when there are one or two.
/// @param phi1_index, omega1_index  where φ1 and ω1 sit in q (1 and n+1 for n DoF).
ControllabilityAnalysis analyze_controllability(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                                const Eigen::Ref<const Eigen::VectorXd>& B, double u0,
                                                Eigen::Index phi1_index, Eigen::Index omega1_index,
                                                double tolerance = 1e-9);

/// The 6-state segway: analyze_controllability(linearize(model)).
ControllabilityAnalysis analyze_controllability(const SegwayModel& model);

/// The rigid pendulum itself (φ2 ≡ φ1, a 2-DoF model): its λ1 and its tilt limit, where
/// both links lean together. Its λ1 and ω1⁰ are the c0 → ∞ limits of the flexible model's.
ControllabilityAnalysis analyze_rigid_pendulum(const SegwayParams& params);

/// The stiffness at which analyze_stiff_limit() evaluates the flexible model.
inline constexpr double kStiffLimitC0 = 1e8;

/// The horizontal asymptote of Fig. 3: φ1⁰ of the flexible model as c0 → ∞ (evaluated at
/// c0 = kStiffLimitC0, where it has converged to better than 1e-5 relative). It is not the
/// rigid pendulum's tilt limit: Fig. 3's state has φ2 = 0, which stretches the spring, and the
/// stiff joint shares that deflection between the links.
ControllabilityAnalysis analyze_stiff_limit(const SegwayParams& params);

}  // namespace segway
