#pragma once
/// @file
/// The null-controllable region of a two-dimensional anti-stable system under a bounded
/// input (Hu & Lin, *Control Systems with Actuator Saturation*, ch. 2):
/// @f[ z' = \Lambda z + b u, \quad |u| \le u_0, @f]
/// Λ 2×2 with both eigenvalues in Re λ > 0 (two real ones, or a complex pair), (Λ, b)
/// controllable. The set of states that some admissible input brings to 0 is
/// @f[ \mathcal C = \{ -\textstyle\int_0^\infty e^{-\Lambda t} b\, u(t)\, dt : |u| \le u_0 \}, @f]
/// bounded, convex and symmetric, with support function
/// @f[ h(\eta) = u_0 \textstyle\int_0^\infty |\eta \cdot e^{-\Lambda t} b|\, dt. @f]
/// Its boundary is traced by the extremal bang-bang inputs u = −u0·sign(η·e^{−Λt}b): for two
/// real eigenvalues one switch at τ ∈ [0, ∞],
/// @f[ \pm u_0 \Lambda^{-1} (I - 2 e^{-\Lambda \tau}) b, @f]
/// for a complex pair σ ± iω a switch every T = π/ω, the first at t0 ∈ [0, T],
/// @f[ \pm u_0 \Lambda^{-1} \left(I - \tfrac{2}{1 - e^{-\sigma T}} e^{-\Lambda t_0}\right) b. @f]
/// Derivation: docs/controllers.md. Pure math, no allocation after construction.

#include <vector>

#include <Eigen/Dense>

namespace segway {

class NullControllableRegion2 {
 public:
  /// Traces the boundary as a convex polygon whose vertices lie on the exact boundary, refined
  /// until every edge is within `tolerance` (relative to the region's size) of the curve.
  /// @throws std::invalid_argument when u0 ≤ 0, an eigenvalue of Λ has Re λ ≤ 0, or (Λ, b) is
  ///         not controllable (the message says which).
  NullControllableRegion2(const Eigen::Matrix2d& Lambda, const Eigen::Vector2d& b, double u0,
                          double tolerance = 1e-7);

  /// The Minkowski gauge: the r with z on the boundary of r·C (< 1 inside, 1 on the boundary,
  /// > 1 where no admissible input can bring z to 0). Of the polygon, which lies inside C, so
  /// never below the exact gauge and above it by at most ~tolerance.
  double gauge(const Eigen::Vector2d& z) const noexcept;
  /// ∇gauge at z: the outward normal of the polygon's edge the ray through z meets, scaled by
  /// the edge's inverse distance from 0 (gauge = ∇gauge·z). Zero at z = 0.
  Eigen::Vector2d gauge_gradient(const Eigen::Vector2d& z) const noexcept;
  /// The voltage that decreases the gauge fastest: −u0·sign(∇gauge·b) (−u0 on a tie).
  double steepest_input(const Eigen::Vector2d& z) const noexcept;

  /// h(η) = max over the polygon of η·z (≤ the exact support, by at most ~tolerance).
  double support(const Eigen::Vector2d& eta) const noexcept;
  /// The exact extremal boundary point in direction η: u0 ∫0^∞ e^{-Λt} b sign(η·e^{-Λt} b) dt,
  /// from the closed form of the switch times (not from the polygon).
  Eigen::Vector2d extremal_point(const Eigen::Vector2d& eta) const;

  /// Area of C (the polygon's, by the shoelace formula).
  double area() const noexcept { return area_; }
  /// The boundary, counter-clockwise, starting at the vertex of smallest polar angle.
  const std::vector<Eigen::Vector2d>& boundary() const noexcept { return vertices_; }

  const Eigen::Matrix2d& Lambda() const noexcept { return Lambda_; }
  const Eigen::Vector2d& b() const noexcept { return b_; }
  /// True for a complex pair σ ± iω (then infinitely many switches on the extremals).
  bool complex_pair() const noexcept { return complex_; }

  /// e^{−Λt}, in closed form for a 2×2 matrix.
  Eigen::Matrix2d exp_neg(double t) const noexcept;

 private:
  /// The half boundary from −p_end to p_end as the parameter s goes from 0 to 1.
  Eigen::Vector2d half_boundary(double s) const noexcept;
  std::size_t edge_of(const Eigen::Vector2d& z) const noexcept;

  Eigen::Matrix2d Lambda_, Lambda_inv_;
  Eigen::Vector2d b_;
  double u0_;
  bool complex_ = false;
  double mean_ = 0, delta_ = 0;  ///< Λ = mean·I + N, N² = delta·I
  double slow_rate_ = 0;         ///< real pair: the smaller eigenvalue; complex: σ
  double period_ = 0;            ///< complex pair: T = π/ω
  double periodic_factor_ = 0;   ///< complex pair: 2/(1 − e^{−σT})
  std::vector<Eigen::Vector2d> vertices_;
  std::vector<double> angles_;          ///< polar angle of each vertex, increasing
  std::vector<Eigen::Vector2d> normals_;  ///< edge k (vertex k to k+1): n with n·z = 1 on it
  double area_ = 0;
};

}  // namespace segway
