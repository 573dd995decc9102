#include "control/rider.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "analysis/controllability.h"
#include "control/law_factory.h"
#include "control/two_mode_law.h"

namespace segway {
namespace {
SegwayParams with_m2(SegwayParams p, double m2) {
  p.m2 = m2;
  return p;
}

void check(const RiderSpec& s) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("controller.rider: " + what); };
  if (!(s.m2_min > 0) || !(s.m2_max > s.m2_min)) bad("the range needs 0 < m2_min < m2_max");
  if (!(s.grid_kg > 0) || s.grid_kg > s.m2_max - s.m2_min) bad("grid_kg must be > 0 and within the range");
  if (!(s.memory_s > 0)) bad("memory_s must be > 0");
  if (!(s.max_rate_kg_s > 0)) bad("max_rate_kg_s must be > 0");
  if (!(s.min_information >= 0)) bad("min_information must be >= 0");
  if (!(s.information_floor > 0)) bad("information_floor must be > 0");
  if (s.estimator != "fit" && s.estimator != "ekf") bad("estimator must be fit or ekf (got " + s.estimator + ")");
  if (!(s.ekf_walk_kg > 0) || !(s.ekf_angle_noise > 0) || !(s.ekf_imu_noise > 0) || !(s.ekf_gyro_noise > 0) ||
      !(s.ekf_converged_kg > 0))
    bad("the ekf's walk, noises and converged_kg must be > 0");
}

/// The rider the law answers for moves toward the fit (within the range) at most max_rate_kg_s.
void slew_towards(double& estimate, double fit, const RiderSpec& s, double dt) noexcept {
  if (!std::isfinite(fit)) return;
  const double step = s.max_rate_kg_s * dt;
  estimate += std::clamp(std::clamp(fit, s.m2_min, s.m2_max) - estimate, -step, step);
}

/// The law's rider has reached the fit (within 1 kg, the fit taken within the range).
bool reached(double estimate, double fit, const RiderSpec& s) noexcept {
  return std::isfinite(fit) && std::abs(std::clamp(fit, s.m2_min, s.m2_max) - estimate) < 1.0;
}

/// The model's residual r = A ω' + Bω² + ∂Π/∂φ + ∂Φ/∂ω − Q at state x with acceleration dw.
Vector3 residual(const SegwayModel& m, const Vector6& x, const Vector3& dw, double u) noexcept {
  const Vector3 phi = x.head<3>(), omega = x.tail<3>();
  return m.mass_matrix(phi) * dw + m.velocity_terms(phi, omega) + m.potential_gradient(phi) +
         m.dissipation_gradient(omega) - m.generalized_force(u, omega);
}
}  // namespace

RiderEstimator::RiderEstimator(const SegwayParams& nominal, const RiderSpec& spec)
    : spec_((check(spec), spec)),
      model_a_(with_m2(nominal, 1.0)),
      model_b_(with_m2(nominal, 2.0)),
      a_(1.0),
      b_(2.0),
      fit_(NAN),
      estimate_(std::clamp(nominal.m2, spec.m2_min, spec.m2_max)) {}

void RiderEstimator::update(const Vector6& x_start, const Vector6& x_end, double u_held, double dt) noexcept {
  if (!(dt > 0) || !std::isfinite(dt) || !std::isfinite(u_held) || !x_start.allFinite() || !x_end.allFinite()) return;
  const Vector6 mid = 0.5 * (x_start + x_end);
  const Vector3 dw = (x_end.tail<3>() - x_start.tail<3>()) / dt;
  const Vector3 ra = residual(model_a_, mid, dw, u_held), rb = residual(model_b_, mid, dw, u_held);
  const Vector3 g = (rb - ra) / (b_ - a_);
  const Vector3 h = ra - a_ * g;
  const double keep = std::exp(-dt / spec_.memory_s);
  s_gg_ = keep * s_gg_ + g.squaredNorm();
  s_gh_ = keep * s_gh_ + g.dot(h);
  ++updates_;
  // The fit is a ratio: old and new samples fade alike, so a weakly excited stretch still
  // moves it towards what it says; only when nothing is excited at all (upright at rest,
  // where every m2 fits) does it hold.
  if (s_gg_ > spec_.information_floor) fit_ = -s_gh_ / s_gg_;
  informed_ = informed_ || s_gg_ > spec_.min_information;
  slew_towards(estimate_, fit_, spec_, dt);
}

bool RiderEstimator::converged() const noexcept { return informed_ && reached(estimate_, fit_, spec_); }

RiderEkf::RiderEkf(const SegwayParams& nominal, const RiderSpec& spec)
    : nominal_(nominal), spec_((check(spec), spec)), estimate_(std::clamp(nominal.m2, spec.m2_min, spec.m2_max)) {
  z_.setZero();
  z_[6] = nominal.m2;
  P_.setZero();
  // What is known of m2 at start: the configured rider, give or take half the range.
  P_(6, 6) = std::pow(0.5 * (spec.m2_max - spec.m2_min), 2);
  r_ << spec.ekf_angle_noise * spec.ekf_angle_noise, spec.ekf_imu_noise * spec.ekf_imu_noise,
      spec.ekf_angle_noise * spec.ekf_angle_noise, spec.ekf_gyro_noise * spec.ekf_gyro_noise;
}

SegwayModel RiderEkf::model_at(double m2) const noexcept {
  SegwayParams p = nominal_;
  p.m2 = std::clamp(m2, 0.2 * spec_.m2_min, 2.0 * spec_.m2_max);  // a model the constructor accepts
  return SegwayModel(p);
}

void RiderEkf::restart(const Vector6& x) noexcept {
  if (!x.allFinite()) return;
  z_.head<6>() = x;
  const double m2_var = P_(6, 6);
  P_.setZero();
  P_.diagonal().head<6>() << r_[0], r_[1], r_[2], r_[0], r_[3], r_[0];
  P_(6, 6) = m2_var;
  started_ = true;
}

void RiderEkf::update(const Vector6& x, double u, double dt) noexcept {
  if (!started_) return restart(x);
  if (!(dt > 0) || !std::isfinite(dt) || !std::isfinite(u) || !x.allFinite()) return;
  // Predict: the model over the period, its Jacobian by finite differences.
  // Two models: the rider estimated, and 1 g heavier for m2's column.
  constexpr double kStateStep = 1e-6, kMassStep = 1e-3;
  const SegwayModel now = model_at(z_[6]), heavier = model_at(z_[6] + kMassStep);
  Vector7 zp;
  zp.head<6>() = rk4_step(now, z_.head<6>(), u, dt);
  zp[6] = z_[6];
  Matrix7 F = Matrix7::Identity();
  for (int j = 0; j < 6; ++j) {
    Vector6 d = z_.head<6>();
    d[j] += kStateStep;
    F.block<6, 1>(0, j) = (rk4_step(now, d, u, dt) - zp.head<6>()) / kStateStep;
  }
  F.block<6, 1>(0, 6) = (rk4_step(heavier, z_.head<6>(), u, dt) - zp.head<6>()) / kMassStep;
  Matrix7 Q = Matrix7::Zero();
  // The state's own process noise: what the model leaves out over a period (the other
  // parameters, the voltage's timing), as a small share of the measurements' noise.
  Q.diagonal().head<6>() << 1e-3 * r_[0], 1e-3 * r_[1], 1e-3 * r_[2], 1e-2 * r_[3], 1e-2 * r_[3], 1e-2 * r_[3];
  Q(6, 6) = spec_.ekf_walk_kg * spec_.ekf_walk_kg * dt;
  const Matrix7 Pp = F * P_ * F.transpose() + Q;
  // Update from φ0, φ1, φ2, ω1.
  constexpr int kMeasured[4] = {kPhi0, kPhi1, kPhi2, kOmega1};
  Eigen::Matrix<double, 4, 7> H = Eigen::Matrix<double, 4, 7>::Zero();
  Eigen::Vector4d y;
  for (int i = 0; i < 4; ++i) {
    H(i, kMeasured[i]) = 1.0;
    y[i] = x[kMeasured[i]] - zp[kMeasured[i]];
  }
  Eigen::Matrix4d S = H * Pp * H.transpose();
  S.diagonal() += r_;
  const Eigen::Matrix<double, 7, 4> K = Pp * H.transpose() * S.llt().solve(Eigen::Matrix4d::Identity());
  z_ = zp + K * y;
  const Matrix7 IKH = Matrix7::Identity() - K * H;
  P_ = IKH * Pp * IKH.transpose() + K * r_.asDiagonal() * K.transpose();  // Joseph form: stays symmetric positive
  ++updates_;
  slew_towards(estimate_, z_[6], spec_, dt);
}

bool RiderEkf::converged() const noexcept {
  return sigma_kg() < spec_.ekf_converged_kg && reached(estimate_, z_[6], spec_);
}

std::vector<double> rider_grid(const RiderSpec& spec) {
  check(spec);
  std::vector<double> grid;
  const int n = static_cast<int>(std::ceil((spec.m2_max - spec.m2_min) / spec.grid_kg - 1e-9));
  for (int i = 0; i <= n; ++i) grid.push_back(std::min(spec.m2_min + i * spec.grid_kg, spec.m2_max));
  return grid;
}

ScheduledLaw::ScheduledLaw(const SegwayParams& nominal, const ControllerSpec& spec, const RiderSpec& rider) {
  for (const double m2 : rider_grid(rider)) {
    const SegwayModel model(with_m2(nominal, m2));
    const ControllabilityAnalysis a = analyze_controllability(model);
    if (!a.strip && canonical_law_name(spec.law) == "maxdoa" && a.unstable_count == 2) {
      laws_.push_back(std::make_unique<TwoModeLaw>(linearize(model), model.params().motor.u0, spec.maxdoa, spec.saturate));
      families_.push_back("maxdoa-2");
    } else {
      laws_.push_back(make_control_law(model, spec));
      families_.push_back(canonical_law_name(spec.law));
    }
    grid_.push_back(m2);
  }
  set_rider(nominal.m2);
}

void ScheduledLaw::set_rider(double m2) noexcept {
  if (!std::isfinite(m2)) return;
  m2_ = std::clamp(m2, grid_.front(), grid_.back());
  std::size_t i = 0;
  while (i + 2 < grid_.size() && grid_[i + 1] <= m2_) ++i;
  lo_ = i;
  w_ = grid_.size() < 2 ? 0.0 : (m2_ - grid_[i]) / (grid_[i + 1] - grid_[i]);
}

double ScheduledLaw::voltage(const Vector6& x) const noexcept {
  const double u_lo = laws_[lo_]->voltage(x);
  if (w_ <= 0 || lo_ + 1 >= laws_.size()) return u_lo;
  return (1.0 - w_) * u_lo + w_ * laws_[lo_ + 1]->voltage(x);
}

RiderOnline::RiderOnline(const SegwayParams& nominal, const ControllerSpec& spec)
    : est_(nominal, spec.rider), law_(nominal, spec, spec.rider) {
  if (spec.rider.estimator == "ekf") ekf_.emplace(nominal, spec.rider);
  estimate_.store(est_.estimate());
}

double RiderOnline::voltage(const Vector6& x, const Vector6& law_state, double plant_time, std::uint64_t seq,
                            double applied_voltage) noexcept {
  // Only consecutive states of one run make a period to fit (a lost state, a restart or a
  // reordered sample makes none); the plant time gives its exact length.
  const bool consecutive = have_prev_ && seq == seq_prev_ + 1;
  if (ekf_) {
    if (consecutive) ekf_->update(x, applied_voltage, plant_time - t_prev_);
    else ekf_->restart(x);
  } else if (consecutive) {
    est_.update(x_prev_, x, applied_voltage, plant_time - t_prev_);
  }
  x_prev_ = x;
  t_prev_ = plant_time;
  seq_prev_ = seq;
  have_prev_ = true;
  const double estimate = ekf_ ? ekf_->estimate() : est_.estimate();
  const double fit = ekf_ ? ekf_->fit() : est_.fit();
  const bool converged = ekf_ ? ekf_->converged() : est_.converged();
  const std::uint64_t updates = ekf_ ? ekf_->updates() : est_.updates();
  law_.set_rider(estimate);
  estimate_.store(estimate, std::memory_order_relaxed);
  fit_.store(fit, std::memory_order_relaxed);
  converged_.store(converged, std::memory_order_relaxed);
  const bool inside = fit >= est_.spec().m2_min && fit <= est_.spec().m2_max;
  status_.store(!converged ? Status::kConverging : (inside ? Status::kConverged : Status::kOutOfRange),
                std::memory_order_relaxed);
  updates_.store(updates, std::memory_order_relaxed);
  // With the filter the law answers its state (the measured one with the model's rates in
  // place of the trackers' lagging ones), in the frame it was asked for.
  if (ekf_) return law_.voltage(law_state + (ekf_->state() - x));
  return law_.voltage(law_state);
}

}  // namespace segway
