#pragma once
/// @file
/// What a control law is built from: the law's name and its parameters, as plain data.
/// The config layer fills it from YAML; make_control_law() (control/law_factory.h) turns it
/// into a ControlLaw for the model it is given, so every law derives its gains from the plant.

#include <array>
#include <complex>
#include <string>
#include <vector>

namespace segway {

/// Pole placement through the Frobenius form (11)-(13).
struct PolePlacementSpec {
  double lambda0 = 3.0;                     ///< all six poles at −λ0 [1/s] unless poles is given
  std::vector<std::complex<double>> poles;  ///< six explicit poles (optional)
};

/// Infinite-horizon LQR: minimises ∫ qᵀQq + r u² dt, Q = diag(q).
struct LqrSpec {
  std::array<double, 6> q = {1.0, 100.0, 100.0, 1.0, 1.0, 1.0};  ///< diag(Q) over (φ0, φ1, φ2, ω0, ω1, ω2)
  double r = 0.01;                                                ///< weight of u² [1/V²]
};

/// The bounded-voltage modal design (docs/controllers.md): the unstable modal coordinate
/// z = e·q gets the authority first; the wheel's zero mode and the slow modes share what
/// is left through an inner saturation.
struct MaxDoaSpec {
  double unstable_rate = 6.0;     ///< α [1/s]: z' = −α z while the outer loop is unsaturated
  double wheel_rate = 1.5;        ///< ε [1/s]: the rate given to the wheel's zero mode
  double wheel_authority = 0.4;   ///< δ ∈ (0, 1): the share of u0 the inner (wheel) loop may use
  double catch_rate = 0.3;        ///< σ [1/s], two unstable modes only: the slower rate of the catching law
};

/// The rider followed online (control/rider.h): the fit of the upper link's mass and the
/// range the law is scheduled over.
struct RiderSpec {
  bool online = false;       ///< estimate the rider and schedule the law (controller service)
  double m2_min = 35.0;      ///< the lightest rider the schedule covers [kg]
  double m2_max = 125.0;     ///< the heaviest [kg]
  double grid_kg = 5.0;      ///< the schedule's spacing [kg]
  double memory_s = 0.5;     ///< forgetting time constant of the fit [s]
  double max_rate_kg_s = 1000.0;  ///< the fastest the law's rider may change [kg/s]
  double min_information = 2.0;  ///< Σ|g|² (forgotten) from which the fit counts as converged
  double information_floor = 1e-5;  ///< below it the data says nothing (at rest upright): the fit holds
  /// "fit": the least-squares fit of (R1) on the rates' differences (exact states); "ekf": an
  /// extended Kalman filter on (x, m2) that reads only what a board measures (φ0, φ1, φ2, ω1),
  /// for states that come through sensors (docs/controllers.md, "The rider online").
  std::string estimator = "fit";
  double ekf_walk_kg = 0.5;          ///< ekf: m2's random walk [kg/√s]
  double ekf_angle_noise = 3e-4;     ///< ekf: the encoders' angles' noise (φ0, φ2) [rad]
  double ekf_imu_noise = 2e-3;       ///< ekf: the IMU angle's (φ1) [rad]
  double ekf_gyro_noise = 1e-2;      ///< ekf: the gyro's (ω1) [rad/s]
  double ekf_converged_kg = 1.5;     ///< ekf: converged once m2's standard deviation is below this [kg]
};

/// Driving at a commanded speed (control/drive.h): the envelope the reference motion keeps to,
/// and what a stale setpoint does.
struct DriveSpec {
  double min_limit_angle_deg = 10.0;  ///< the narrow side's limit angle the envelope keeps at least [deg]
  double envelope_fraction = 0.8;     ///< the envelope: this share of the speed where the narrow side is min_limit_angle_deg
  double max_accel = 0.5;             ///< the reference's largest acceleration [m/s²]
  double max_jerk = 2.0;              ///< the reference's largest jerk [m/s³]: the S-curve's corners
  double position_window = 0.05;      ///< the reference position stays this close to the measured one [m]
  int setpoint_timeout_ms = 250;      ///< a setpoint older than this is lost: the reference stops at max_accel
};

struct ControllerSpec {
  std::string law = "maxdoa";  ///< pole_placement | lqr | maxdoa
  bool saturate = true;        ///< apply |u| ≤ u0 in the law as well as in the plant
  RiderSpec rider;
  DriveSpec drive;
  PolePlacementSpec pole_placement;
  LqrSpec lqr;
  MaxDoaSpec maxdoa;
};

}  // namespace segway
