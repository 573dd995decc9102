#pragma once
/// @file
/// The rider the machine carries, followed while it balances (docs/controllers.md, "The
/// rider online"): an estimate of the upper link's mass m2 from the states received and the
/// voltages applied, and a law scheduled over the range of riders it was designed for.
///
/// The equations of motion (7) are linear in m2: every entry of the mass matrix, the
/// velocity terms and the gravity gradient is a + b·m2 (eq. 14's coefficients). So, with the
/// residual of the model at a sampled state,
///     r(m2) = A(φ; m2) ω' + B(φ, ω; m2) + ∂Π/∂φ(φ; m2) + ∂Φ/∂ω(ω) − Q(u, ω) = h + m2·g,
/// m2 is a scalar least-squares fit of r = 0 over the recent samples (exponential
/// forgetting), with ω' from the difference of consecutive states and the state and the
/// voltage held in between at the midpoint. Everything is precomputed at construction: the
/// updates and the law's voltage allocate nothing and take no lock.

#include <atomic>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "control/control_law.h"
#include "control/controller_spec.h"
#include "model/segway_model.h"

namespace segway {


/// The recursive fit of m2. One thread (the controller's law thread).
class RiderEstimator {
 public:
  /// @throws std::invalid_argument on a spec out of range.
  RiderEstimator(const SegwayParams& nominal, const RiderSpec& spec);

  /// One period: the states at its start and end, dt apart, and the voltage held in it.
  /// A non-finite input or dt ≤ 0 is skipped.
  void update(const Vector6& x_start, const Vector6& x_end, double u_held, double dt) noexcept;

  /// The rider for the law: the fit, slewed at most max_rate_kg_s and within [m2_min, m2_max].
  double estimate() const noexcept { return estimate_; }
  /// The unslewed least-squares value (NaN before any information).
  double fit() const noexcept { return fit_; }
  /// The information the fit has now (Σ|g|², forgotten).
  double information() const noexcept { return s_gg_; }
  /// The fit has had enough information once (a transient that excited m2), and the slewed
  /// estimate has reached it (within 1 kg).
  bool converged() const noexcept;
  std::uint64_t updates() const noexcept { return updates_; }
  const RiderSpec& spec() const noexcept { return spec_; }

 private:
  RiderSpec spec_;
  SegwayModel model_a_, model_b_;  ///< the model at m2 = a and m2 = b: the residual's two points
  double a_, b_;
  double s_gg_ = 0, s_gh_ = 0;
  bool informed_ = false;
  double fit_;
  double estimate_;
  std::uint64_t updates_ = 0;
};

/// The rider as a Kalman filter would follow it (controller.rider.estimator: ekf): an extended
/// Kalman filter on z = (x, m2), the model (7) integrated over each period (RK4, the voltage
/// held) with m2 a random walk, updated from the channels a board measures: φ0 and φ2 (the
/// encoders), φ1 and ω1 (the IMU's angle and gyro). The estimated rates a tracking loop
/// makes of the encoders (ω0, ω2), which lag, are not read. The Jacobian is by finite
/// differences (8 RK4 steps a period). Fixed-size: allocation-free. One thread.
class RiderEkf {
 public:
  /// @throws std::invalid_argument on a spec out of range.
  RiderEkf(const SegwayParams& nominal, const RiderSpec& spec);
  /// A new run, or a lost state: the state restarts at x, what is known of m2 is kept.
  void restart(const Vector6& x) noexcept;
  /// One period of dt, the voltage u_held over it, ending at the measured state x.
  void update(const Vector6& x, double u_held, double dt) noexcept;
  double estimate() const noexcept { return estimate_; }
  double fit() const noexcept { return z_[6]; }
  double sigma_kg() const noexcept { return std::sqrt(P_(6, 6)); }
  /// The filtered state (after the last update): every rate from the model, none lagging.
  Vector6 state() const noexcept { return z_.head<6>(); }
  bool converged() const noexcept;
  std::uint64_t updates() const noexcept { return updates_; }

 private:
  using Vector7 = Eigen::Matrix<double, 7, 1>;
  using Matrix7 = Eigen::Matrix<double, 7, 7>;
  SegwayModel model_at(double m2) const noexcept;
  SegwayParams nominal_;
  RiderSpec spec_;
  Vector7 z_;
  Matrix7 P_;
  Eigen::Vector4d r_;  ///< the measurements' variances
  double estimate_;
  bool started_ = false;
  std::uint64_t updates_ = 0;
};

/// The riders the schedule is built for: m2_min, every grid_kg, and m2_max.
/// @throws std::invalid_argument on a spec out of range.
std::vector<double> rider_grid(const RiderSpec& spec);

/// The configured law at each m2 of a grid over the rider range, blended linearly between the
/// two nearest: where the linearisation has one unstable mode the configured law (maxdoa's
/// strip needs exactly one), where it has two LQR (controller.lqr), which stabilises either.
class ScheduledLaw final : public ControlLaw {
 public:
  /// @throws std::invalid_argument on a range the model refuses.
  ScheduledLaw(const SegwayParams& nominal, const ControllerSpec& spec, const RiderSpec& rider);

  /// The rider the law is for from now on (clamped to the range). Same thread as voltage().
  void set_rider(double m2) noexcept;
  double rider() const noexcept { return m2_; }

  double voltage(const Vector6& x) const noexcept override;

  /// The grid, and which family each point uses ("maxdoa", "lqr", ...).
  const std::vector<double>& grid() const { return grid_; }
  const std::vector<std::string>& families() const { return families_; }

 private:
  std::vector<double> grid_;
  std::vector<std::string> families_;
  std::vector<std::unique_ptr<ControlLaw>> laws_;
  double m2_ = 0;
  std::size_t lo_ = 0;
  double w_ = 0;  ///< weight of laws_[lo_ + 1]
};

/// The controller's rider online (controller.rider.online): on each state the fit takes the
/// period since the previous state of the same run — the state, its plant time, and the
/// voltage the plant reports applied at its end (the one held in it, saturation and stale
/// periods included) — then the scheduled law answers for the estimated rider.
class RiderOnline {
 public:
  /// @throws std::invalid_argument on a bad spec or a rider range the model refuses.
  RiderOnline(const SegwayParams& nominal, const ControllerSpec& spec);
  double voltage(const Vector6& x, double plant_time, std::uint64_t seq, double applied_voltage) noexcept {
    return voltage(x, x, plant_time, seq, applied_voltage);
  }
  /// The same, with the law answering law_state (driving: the deviation from the reference
  /// motion) while the fit takes the measured state x.
  double voltage(const Vector6& x, const Vector6& law_state, double plant_time, std::uint64_t seq,
                 double applied_voltage) noexcept;
  const ScheduledLaw& law() const noexcept { return law_; }
  /// The estimator's state as last published by the law's thread: any thread may read it.
  double estimate_kg() const noexcept { return estimate_.load(std::memory_order_relaxed); }
  double fit_kg() const noexcept { return fit_.load(std::memory_order_relaxed); }
  bool converged() const noexcept { return converged_.load(std::memory_order_relaxed); }
  /// What the supervisor is told (VoltageCommand.rider_status): converging, converged inside
  /// [m2_min, m2_max], or converged outside it.
  enum class Status : std::uint8_t { kConverging = 1, kConverged = 2, kOutOfRange = 3 };
  Status status() const noexcept { return status_.load(std::memory_order_relaxed); }
  std::uint64_t updates() const noexcept { return updates_.load(std::memory_order_relaxed); }

 private:
  std::atomic<double> estimate_{0}, fit_{NAN};
  std::atomic<bool> converged_{false};
  std::atomic<Status> status_{Status::kConverging};
  std::atomic<std::uint64_t> updates_{0};
  RiderEstimator est_;
  std::optional<RiderEkf> ekf_;  ///< estimator "ekf": it estimates, est_ is not fed
  ScheduledLaw law_;
  Vector6 x_prev_ = Vector6::Zero();
  double t_prev_ = 0;
  std::uint64_t seq_prev_ = 0;
  bool have_prev_ = false;
};

}  // namespace segway
