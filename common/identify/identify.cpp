#include "identify/identify.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <ceres/ceres.h>

namespace segway::identify {

namespace {

constexpr int kP = 7;  // m2, r2, rho2, c0, b0, c_u, c_v (and π's seven)
using VectorP = Eigen::Matrix<double, kP, 1>;
using MatrixP = Eigen::Matrix<double, kP, kP>;

const std::vector<std::string> kNames{"m2", "r2", "rho2", "c0", "b0", "c_u", "c_v"};
const std::vector<std::string> kKeys{"plant.link2.mass",         "plant.link2.com_distance", "plant.link2.radius_of_gyration",
                                     "plant.spring.stiffness",   "plant.spring.damping",     "plant.motor.c_u",
                                     "plant.motor.c_v"};

std::string fmt(const char* f, double a, double b = 0, double c = 0) {
  char s[200];
  std::snprintf(s, sizeof s, f, a, b, c);
  return s;
}

/// The seven's fields of p, in kNames' order (const fields for a const p).
template <class Params>
auto fields_of(Params& p) {
  return std::array{&p.m2, &p.r2, &p.rho2, &p.c0, &p.b0, &p.motor.c_u, &p.motor.c_v};
}

VectorP physical_of(const SegwayParams& p) {
  const auto f = fields_of(p);
  VectorP v;
  for (int j = 0; j < kP; ++j) v[j] = *f[static_cast<std::size_t>(j)];
  return v;
}

SegwayParams with_physical(SegwayParams p, const VectorP& v) {
  const auto f = fields_of(p);
  for (int j = 0; j < kP; ++j) *f[static_cast<std::size_t>(j)] = v[j];
  return p;
}

/// The median step between samples: the run's period (overruns aside).
double median_step(const Run& r) {
  std::vector<double> steps(r.t.size() - 1);
  for (std::size_t k = 1; k < r.t.size(); ++k) steps[k - 1] = r.t[k] - r.t[k - 1];
  std::nth_element(steps.begin(), steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2), steps.end());
  return steps[steps.size() / 2];
}

/// The standard deviation of value(k) over k < n.
template <class Value>
double spread(std::size_t n, Value&& value) {
  double mean = 0, ss = 0;
  for (std::size_t k = 0; k < n; ++k) mean += value(k);
  mean /= static_cast<double>(n);
  for (std::size_t k = 0; k < n; ++k) ss += (value(k) - mean) * (value(k) - mean);
  return std::sqrt(ss / static_cast<double>(n));
}

/// The voltage held over interval k (from t[k-1] to t[k]), averaged over it: the previous one
/// until the delay, then the new one.
double held_average(const Run& r, std::size_t k) {
  const double h = r.t[k] - r.t[k - 1];
  const double d = std::clamp(r.delay_s[k], 0.0, h);
  return (r.u[k - 1] * d + r.u[k] * (h - d)) / h;
}

/// One interval of the plant: the voltage before the delay, then the new one.
Vector6 step_interval(const SegwayModel& m, const Vector6& x, double u_before, double u_after, double h, double delay) {
  const double d = std::clamp(delay, 0.0, h);
  Vector6 y = x;
  if (d > 1e-9) y = rk4_step(m, y, u_before, d);
  if (h - d > 1e-9) y = rk4_step(m, y, u_after, h - d);
  return y;
}

/// Zero-phase second-order Butterworth low-pass (forward and backward), edges padded by
/// reflection so that they start at rest.
void filtfilt(std::vector<double>& v, double cutoff_hz, double fs) {
  const std::size_t n = v.size();
  if (n < 8 || cutoff_hz <= 0 || cutoff_hz >= 0.45 * fs) return;
  const double k = std::tan(M_PI * cutoff_hz / fs);
  const double q = std::sqrt(2.0);
  const double norm = 1.0 / (1.0 + k * q + k * k);
  const double b0 = k * k * norm, b1 = 2 * b0, b2 = b0;
  const double a1 = 2.0 * (k * k - 1.0) * norm, a2 = (1.0 - k * q + k * k) * norm;
  const std::size_t pad = std::min<std::size_t>(n - 1, static_cast<std::size_t>(3.0 * fs / cutoff_hz));
  std::vector<double> w;
  w.reserve(n + 2 * pad);
  for (std::size_t i = pad; i > 0; --i) w.push_back(2 * v[0] - v[i]);
  w.insert(w.end(), v.begin(), v.end());
  for (std::size_t i = 1; i <= pad; ++i) w.push_back(2 * v[n - 1] - v[n - 1 - i]);
  auto pass = [&](auto begin, auto end) {
    double x1 = *begin, x2 = *begin, y1 = *begin, y2 = *begin;
    for (auto it = begin; it != end; ++it) {
      const double x0 = *it;
      const double y0 = b0 * x0 + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
      x2 = x1;
      x1 = x0;
      y2 = y1;
      y1 = y0;
      *it = y0;
    }
  };
  pass(w.begin(), w.end());
  pass(w.rbegin(), w.rend());
  std::copy(w.begin() + static_cast<std::ptrdiff_t>(pad), w.begin() + static_cast<std::ptrdiff_t>(pad + n), v.begin());
}

/// Least squares with a cluster-robust covariance: the residuals of one cluster (a stretch
/// of the run) may be correlated, those of different clusters are taken as independent.
struct LeastSquares {
  VectorP theta = VectorP::Zero();
  MatrixP cov = MatrixP::Constant(NAN);
  double rms = NAN;
  double reciprocal_condition = 0;
  VectorP null_direction = VectorP::Zero();
};

LeastSquares solve_clustered(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const std::vector<int>& cluster) {
  LeastSquares ls;
  // Columns scaled to unit norm: the condition then speaks of the run, not of the units.
  VectorP scale;
  for (int j = 0; j < kP; ++j) scale[j] = A.col(j).norm() > 0 ? 1.0 / A.col(j).norm() : 1.0;
  const Eigen::MatrixXd As = A * scale.asDiagonal();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(As, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const auto& s = svd.singularValues();
  ls.reciprocal_condition = s[kP - 1] / s[0];
  ls.null_direction = svd.matrixV().col(kP - 1);
  if (!(ls.reciprocal_condition > 1e-9)) return ls;
  const VectorP ts = svd.solve(b);
  ls.theta = scale.asDiagonal() * ts;
  const Eigen::VectorXd r = b - A * ls.theta;
  ls.rms = std::sqrt(r.squaredNorm() / static_cast<double>(r.size()));
  const MatrixP bread = (As.transpose() * As).inverse();
  MatrixP meat = MatrixP::Zero();
  VectorP g = VectorP::Zero();
  int current = cluster.empty() ? 0 : cluster[0];
  for (Eigen::Index i = 0; i <= r.size(); ++i) {
    if (i == r.size() || cluster[static_cast<std::size_t>(i)] != current) {
      meat += g * g.transpose();
      g.setZero();
      if (i == r.size()) break;
      current = cluster[static_cast<std::size_t>(i)];
    }
    g += As.row(i).transpose() * r[i];
  }
  const MatrixP cs = bread * meat * bread;
  ls.cov = scale.asDiagonal() * cs * scale.asDiagonal();
  return ls;
}

/// The channels stage 2 fits: what a board measures (the encoders' angles, the IMU's angle
/// and rate). The other rates are estimates (a tracking loop's, which lags): they enter only
/// through each segment's initial state, which is fitted too (multiple shooting).
constexpr int kChannels[] = {kPhi0, kPhi1, kPhi2, kOmega1};
constexpr int kNumChannels = 4;

/// Stage 2's cost of one segment: the model integrated from the segment's initial state (the
/// recorded one plus a fitted offset) under the recorded voltages, against the recorded
/// states (every `stride`-th sample), each channel divided by its spread over the run.
class SegmentCost {
 public:
  SegmentCost(const Run& run, std::size_t begin, std::size_t end, std::size_t stride, const SegwayParams& base,
              const VectorP& p0, const Vector6& sigma)
      : run_(run), begin_(begin), end_(end), stride_(stride), base_(base), p0_(p0), sigma_(sigma) {}

  int residuals() const { return static_cast<int>(kNumChannels * ((end_ - begin_ - 1) / stride_)); }

  /// params[0]: the relative changes of the seven parameters; params[1]: the initial state's offset.
  bool operator()(double const* const* params, double* residual) const {
    VectorP p;
    for (int i = 0; i < kP; ++i) p[i] = p0_[i] * (1.0 + params[0][i]);
    const SegwayParams physical = with_physical(base_, p);
    try {
      validate(physical);
    } catch (const std::invalid_argument&) {
      return false;
    }
    const SegwayModel model(physical);
    Vector6 x = run_.x[begin_] + Eigen::Map<const Vector6>(params[1]);
    int out = 0;
    const int n = residuals();
    for (std::size_t k = begin_ + 1; k < end_ && out < n; ++k) {
      x = step_interval(model, x, run_.u[k - 1], run_.u[k], run_.t[k] - run_.t[k - 1], run_.delay_s[k]);
      if (!x.allFinite()) return false;
      if ((k - begin_) % stride_ == 0) {
        for (int c : kChannels) residual[out++] = (x[c] - run_.x[k][c]) / sigma_[c];
      }
    }
    return out == n;
  }

 private:
  const Run& run_;
  std::size_t begin_, end_, stride_;
  SegwayParams base_;
  VectorP p0_;
  Vector6 sigma_;
};

Parameter make_parameter(const std::string& name, const std::string& key, double value, double se, double prior,
                         double max_rel) {
  return {name, key, value, se, prior, std::isfinite(value) && std::isfinite(se) && se <= max_rel * std::abs(value)};
}

}  // namespace

void check(const Run& run, const Options& o) {
  constexpr double kMaxStepPeriods = 50.5;
  const std::string& src = run.source;
  const std::size_t n = run.t.size();
  if (run.x.size() != n || run.u.size() != n || run.delay_s.size() != n)
    throw std::invalid_argument(src + ": the run's columns differ in length");
  if (n < 3) throw std::invalid_argument(src + ": too short: " + std::to_string(n) + " samples");
  for (std::size_t k = 0; k < n; ++k) {
    static const char* cols[] = {"phi0", "phi1", "phi2", "omega0", "omega1", "omega2", "u"};
    if (!std::isfinite(run.t[k])) throw std::invalid_argument(src + ": sample " + std::to_string(k) + ": t is not finite");
    for (int c = 0; c < 7; ++c)
      if (!std::isfinite(c < 6 ? run.x[k][c] : run.u[k]))
        throw std::invalid_argument(src + ": sample " + std::to_string(k) + " (t = " + fmt("%.6g", run.t[k]) + " s): " +
                                    cols[c] + " is not finite");
  }
  const double period = median_step(run);
  if (!(period > 0)) throw std::invalid_argument(src + ": time does not increase (median step " + fmt("%g", period) + " s)");
  // A real-time loop that overran measured once for several periods: such a step is kept out
  // of the fit (identify()), since when its voltages changed is not known. A step no loop
  // that stayed up could take is a gap: lost rows.
  for (std::size_t k = 1; k < n; ++k) {
    const double d = run.t[k] - run.t[k - 1];
    if (!(d > 0.5 * period) || (!run.complete && d > kMaxStepPeriods * period))
      throw std::invalid_argument(src + ": a gap in the samples at t = " + fmt("%.6g", run.t[k - 1]) + " s (sample " +
                                  std::to_string(k - 1) + "): the next comes " + fmt("%.4g", d / period) +
                                  " periods later; identify needs every period (a run without gaps)");
  }
  const double seconds = run.t.back() - run.t.front();
  if (seconds < o.min_seconds)
    throw std::invalid_argument(src + ": too short: " + fmt("%.3g", seconds) + " s of samples, identify needs at least " +
                                fmt("%.3g", o.min_seconds) + " s");
  const double sd = spread(n, [&](std::size_t k) { return run.u[k]; });
  if (sd < o.min_voltage_std)
    throw std::invalid_argument(src + ": no excitation: the voltage varies by " + fmt("%.3g", sd) +
                                " V (standard deviation) over the run, identify needs at least " +
                                fmt("%.3g", o.min_voltage_std) +
                                " V; a machine balancing at rest says nothing of its parameters "
                                "(record a run with segway-controller --excite chirp)");
}

Result identify(const Run& run, const SegwayParams& prior, const Options& o) {
  check(run, o);
  validate(prior);
  Result res;
  const std::size_t n = run.t.size();
  res.samples = n;
  res.seconds = run.t.back() - run.t.front();
  res.period = median_step(run);
  const double fs = 1.0 / res.period;
  // Intervals the loop overran (measured more than 1.5 periods after the one before): the
  // voltage's history inside them is not known, so neither stage uses them.
  std::vector<bool> overrun(n, false);  // overrun[k]: the interval ending at sample k
  for (std::size_t k = 1; k < n; ++k) overrun[k] = run.t[k] - run.t[k - 1] > 1.5 * res.period;
  const auto overruns = static_cast<std::size_t>(std::count(overrun.begin(), overrun.end(), true));
  if (overruns > 0)
    res.notes.push_back(std::to_string(overruns) + " interval" + (overruns == 1 ? "" : "s") +
                        " where the loop overran (a state measured more than 1.5 periods after the one before) "
                        "left out of both stages");

  // ---- Stage 1: the midpoint equations, linear in π ----
  // The known part of each coefficient: eq. 14 without the second link.
  const double R = prior.R, l = prior.l, g = prior.g;
  SegwayParams no_rider = prior;
  no_rider.m2 = 0;
  const InertiaCoefficients known = inertia_coefficients(no_rider);
  const double a00k = known.a00, a01k = known.a01, a11k = known.a11;
  const std::size_t m = n - 1;  // intervals
  // cols[row][j]: column j (7 of π, then the right side) of equation row `row`, over the intervals.
  std::vector<std::vector<double>> cols[3];
  for (auto& c : cols) c.assign(kP + 1, std::vector<double>(m));
  for (std::size_t k = 1; k < n; ++k) {
    const std::size_t i = k - 1;
    const double h = run.t[k] - run.t[k - 1];
    const Vector6 xm = 0.5 * (run.x[k - 1] + run.x[k]);
    const Vector3 w = xm.tail<3>();
    const Vector3 a = (run.x[k].tail<3>() - run.x[k - 1].tail<3>()) / h;
    const double u = held_average(run, k);
    const double c1 = std::cos(xm[1]), s1 = std::sin(xm[1]), c2 = std::cos(xm[2]), s2 = std::sin(xm[2]);
    const double c12 = std::cos(xm[1] - xm[2]), s12 = std::sin(xm[1] - xm[2]);
    const double d = xm[1] - xm[2], dd = w[1] - w[2], slip = w[1] - w[0];
    const double t01 = c1 * a[1] - s1 * w[1] * w[1], t02 = c2 * a[2] - s2 * w[2] * w[2];
    const double row0[kP + 1] = {R * R * a[0] + l * R * t01, R * t02, 0, 0, 0, u, -slip, -(a00k * a[0] + a01k * t01)};
    const double row1[kP + 1] = {l * R * c1 * a[0] + l * l * a[1] - g * l * s1,
                                 l * (c12 * a[2] + s12 * w[2] * w[2]),
                                 0,
                                 d,
                                 dd,
                                 -u,
                                 slip,
                                 -(a01k * c1 * a[0] + a11k * a[1] - g * a01k / R * s1)};
    const double row2[kP + 1] = {0, R * c2 * a[0] + l * (c12 * a[1] - s12 * w[1] * w[1]) - g * s2, a[2], -d, -dd, 0, 0, 0};
    const double* equation[3] = {row0, row1, row2};
    for (int e = 0; e < 3; ++e)
      for (int j = 0; j <= kP; ++j) cols[e][j][i] = equation[e][j];
  }
  if (o.cutoff_hz > 0)
    for (auto& c : cols)
      for (auto& col : c) filtfilt(col, o.cutoff_hz, fs);
  // The filter's edges and the run's first moments aside (0.1 s at each end), and the
  // overruns with as long either side (the filter smears them that far).
  const std::size_t edge = std::min<std::size_t>(m / 4, static_cast<std::size_t>(0.1 * fs));
  std::vector<std::size_t> rows;  // the intervals used (interval i ends at sample i + 1)
  {
    std::vector<bool> keep(m, false);
    for (std::size_t i = edge; i + edge < m; ++i) keep[i] = true;
    for (std::size_t k = 1; k < n; ++k)  // interval k - 1 ends at an overrun
      if (overrun[k])
        for (std::size_t j = k - 1 >= edge ? k - 1 - edge : 0; j < std::min(m, k + edge); ++j) keep[j] = false;
    for (std::size_t i = 0; i < m; ++i)
      if (keep[i]) rows.push_back(i);
  }
  if (rows.size() < static_cast<std::size_t>(o.min_seconds * fs / 2))
    throw std::invalid_argument(run.source + ": too few periods without an overrun: " + std::to_string(rows.size()) +
                                " of " + std::to_string(m) + " (the loop overran " + std::to_string(overruns) + " times)");
  const std::size_t used = rows.size();
  const std::size_t cluster_len = std::max<std::size_t>(1, static_cast<std::size_t>(o.segment_seconds * fs));
  Eigen::MatrixXd A(3 * used, kP);
  Eigen::VectorXd b(3 * used);
  std::vector<int> cluster(3 * used);
  double weight[3] = {1, 1, 1};
  LeastSquares ls;
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t i = 0; i < used; ++i)
      for (int row = 0; row < 3; ++row) {
        const std::size_t r = 3 * i + static_cast<std::size_t>(row);
        for (int j = 0; j < kP; ++j) A(static_cast<Eigen::Index>(r), j) = weight[row] * cols[row][j][rows[i]];
        b[static_cast<Eigen::Index>(r)] = weight[row] * cols[row][kP][rows[i]];
        cluster[r] = static_cast<int>(rows[i] / cluster_len);
      }
    ls = solve_clustered(A, b, cluster);
    if (!std::isfinite(ls.rms)) break;
    // Each equation weighted by its own residual's spread (they differ in size and noise).
    for (int row = 0; row < 3; ++row) {
      double ss = 0;
      for (std::size_t i = 0; i < used; ++i) {
        const auto r = static_cast<Eigen::Index>(3 * i + static_cast<std::size_t>(row));
        const double e = b[r] - A.row(r).dot(ls.theta);
        ss += e * e;
      }
      const double sd = std::sqrt(ss / static_cast<double>(used)) / weight[row];
      weight[row] = sd > 0 ? 1.0 / sd : 1.0;
    }
  }
  if (!std::isfinite(ls.rms)) {
    std::string which;
    for (int j = 0; j < kP; ++j)
      if (std::abs(ls.null_direction[j]) > 0.3) which += (which.empty() ? "" : ", ") + kNames[j];
    throw std::invalid_argument(run.source + ": the run does not excite the model enough to fit it (condition " +
                                fmt("%.3g", 1.0 / ls.reciprocal_condition) + "): " + which +
                                " cannot be told apart; record a run with more excitation");
  }
  res.equation_rms = ls.rms;
  const VectorP& pi = ls.theta;
  const MatrixP& C = ls.cov;
  const VectorP prior_phys = physical_of(prior);
  const double prior_pi[kP] = {prior.m2, prior.m2 * prior.r2, prior.m2 * (prior.rho2 * prior.rho2 + prior.r2 * prior.r2),
                               prior.c0, prior.b0, prior.motor.c_u, prior.motor.c_v};
  const char* pi_names[kP] = {"m2", "m2*r2", "m2*(rho2^2+r2^2)", "c0", "b0", "c_u", "c_v"};
  auto se_of = [&](const VectorP& J) { return std::sqrt(std::max(0.0, J.dot(C * J))); };
  for (int j = 0; j < kP; ++j)
    res.base.push_back(make_parameter(pi_names[j], "", pi[j], std::sqrt(std::max(0.0, C(j, j))), prior_pi[j], o.max_relative_se));
  // The model's combinations (eq. 14), affine in π.
  const InertiaCoefficients ic = inertia_coefficients(prior);
  struct Combination {
    const char* name;
    double offset;
    VectorP J;
    double prior;
  };
  auto J = [](std::initializer_list<std::pair<int, double>> e) {
    VectorP v = VectorP::Zero();
    for (auto [i, x] : e) v[i] = x;
    return v;
  };
  const Combination combos[] = {
      {"a00", a00k, J({{0, R * R}}), ic.a00},         {"a01", a01k, J({{0, l * R}}), ic.a01},
      {"a02", 0, J({{1, R}}), ic.a02},                {"a11", a11k, J({{0, l * l}}), ic.a11},
      {"a12", 0, J({{1, l}}), ic.a12},                {"a22", 0, J({{2, 1}}), ic.a22},
      {"k1", g * a01k / R, J({{0, g * l}}), ic.a01 * g / R}, {"k2", 0, J({{1, g}}), ic.a02 * g / R}};
  for (const auto& c : combos)
    res.base.push_back(make_parameter(c.name, "", c.offset + c.J.dot(pi), se_of(c.J), c.prior, o.max_relative_se));
  // Physical parameters, by the delta method.
  VectorP lin = VectorP::Constant(NAN), lin_se = VectorP::Constant(NAN);
  lin[0] = pi[0];
  lin_se[0] = std::sqrt(std::max(0.0, C(0, 0)));
  if (pi[0] > 0) {
    lin[1] = pi[1] / pi[0];
    lin_se[1] = se_of(J({{0, -pi[1] / (pi[0] * pi[0])}, {1, 1 / pi[0]}}));
    const double q = pi[2] / pi[0] - lin[1] * lin[1];
    if (q > 0) {
      lin[2] = std::sqrt(q);
      const VectorP dq = J({{0, -pi[2] / (pi[0] * pi[0]) + 2 * pi[1] * pi[1] / (pi[0] * pi[0] * pi[0])},
                            {1, -2 * pi[1] / (pi[0] * pi[0])},
                            {2, 1 / pi[0]}});
      lin_se[2] = se_of(dq) / (2 * lin[2]);
    }
  }
  for (int j = 3; j < kP; ++j) {
    lin[j] = pi[j];
    lin_se[j] = std::sqrt(std::max(0.0, C(j, j)));
  }
  for (int j = 0; j < kP; ++j)
    res.linear.push_back(make_parameter(kNames[j], kKeys[j], lin[j], lin_se[j], prior_phys[j], o.max_relative_se));
  res.physical = res.linear;

  // ---- Stage 2: output error on the nonlinear model ----
  if (o.refine) {
    Vector6 sigma;
    for (int c = 0; c < 6; ++c) sigma[c] = std::max(spread(n, [&](std::size_t k) { return run.x[k][c]; }), 1e-4);
    const std::size_t seg = std::max<std::size_t>(10, static_cast<std::size_t>(o.segment_seconds * fs));
    const std::size_t stride = std::max<std::size_t>(1, seg / 60);
    // The segments: none crosses an overrun (the next starts at the state measured after it).
    std::vector<std::size_t> starts;
    for (std::size_t s = 0; s + seg < n;) {
      std::size_t cut = 0;
      for (std::size_t k = s + 1; k <= s + seg; ++k)
        if (overrun[k]) cut = k;
      if (cut) {
        s = cut;
        continue;
      }
      starts.push_back(s);
      s += seg;
    }
    // Where stage 2 starts: stage 1's values, or the prior's where they are not physical, or
    // the prior's altogether when its output error is the smaller (noisy states bias stage 1,
    // through its regressor, and may bias it far).
    VectorP from_linear;
    for (int j = 0; j < kP; ++j) {
      const bool usable = std::isfinite(lin[j]) && lin[j] > 0 && lin[j] < 10 * std::max(prior_phys[j], 1e-3);
      from_linear[j] = usable ? lin[j] : std::max(prior_phys[j], 1e-3);
    }
    auto output_error = [&](const VectorP& p) {
      const double zero[kP] = {0, 0, 0, 0, 0, 0, 0}, no_offset[6] = {0, 0, 0, 0, 0, 0};
      const double* params[2] = {zero, no_offset};
      double total = 0;
      for (std::size_t s : starts) {
        const SegmentCost c(run, s, s + seg + 1, stride, prior, p, sigma);
        std::vector<double> r(static_cast<std::size_t>(c.residuals()));
        if (!c(params, r.data())) return static_cast<double>(INFINITY);
        for (double e : r) total += e * e;
      }
      return total;
    };
    const bool from_prior = output_error(prior_phys) < output_error(from_linear);
    const VectorP p0 = from_prior ? prior_phys : from_linear;
    if (from_prior) res.notes.push_back("stage 2 started from the prior: its output error was below stage 1's");
    double delta[kP] = {0, 0, 0, 0, 0, 0, 0};
    ceres::Problem problem;
    std::vector<ceres::CostFunction*> functions;  // the problem's: for the covariance below
    std::vector<std::array<double, 6>> offsets;   // each segment's initial-state offset
    offsets.reserve(n / seg + 1);
    for (std::size_t s : starts) {
      auto* segment = new SegmentCost(run, s, s + seg + 1, stride, prior, p0, sigma);
      const int residuals = segment->residuals();
      auto* f = new ceres::DynamicNumericDiffCostFunction<SegmentCost, ceres::FORWARD>(segment);  // owns it
      f->AddParameterBlock(kP);
      f->AddParameterBlock(6);
      f->SetNumResiduals(residuals);
      offsets.push_back({0, 0, 0, 0, 0, 0});
      problem.AddResidualBlock(f, nullptr, delta, offsets.back().data());
      functions.push_back(f);
    }
    for (int j = 0; j < kP; ++j) problem.SetParameterLowerBound(delta, j, -0.95);
    ceres::Solver::Options so;
    // The offsets are eliminated first (each touches one segment): a Schur complement on the seven.
    so.linear_solver_type = ceres::DENSE_SCHUR;
    so.max_num_iterations = 60;
    so.num_threads = 1;
    so.function_tolerance = 1e-12;
    so.parameter_tolerance = 1e-12;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    res.solver_report = summary.BriefReport();
    res.iterations = static_cast<int>(summary.iterations.size()) - 1;
    if (summary.IsSolutionUsable()) {
      res.refined = true;
      // Cluster-robust covariance, each segment a cluster, over the seven and every offset;
      // the seven's block of it is theirs with the initial states unknown.
      const Eigen::Index dim = kP + 6 * static_cast<Eigen::Index>(functions.size());
      Eigen::MatrixXd bread = Eigen::MatrixXd::Zero(dim, dim), meat = Eigen::MatrixXd::Zero(dim, dim);
      double ss_phi1 = 0;
      std::size_t count_phi1 = 0;
      for (std::size_t s = 0; s < functions.size(); ++s) {
        auto* f = functions[s];
        const int nr = f->num_residuals();
        std::vector<double> r(static_cast<std::size_t>(nr));
        Eigen::Matrix<double, Eigen::Dynamic, kP, Eigen::RowMajor> Jp(nr, kP);
        Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> Jx(nr, 6);
        const double* params[2] = {delta, offsets[s].data()};
        double* jac[2] = {Jp.data(), Jx.data()};
        if (!f->Evaluate(params, r.data(), jac)) continue;
        Eigen::MatrixXd Js = Eigen::MatrixXd::Zero(nr, dim);
        Js.leftCols(kP) = Jp;
        Js.middleCols(kP + 6 * static_cast<Eigen::Index>(s), 6) = Jx;
        const Eigen::Map<const Eigen::VectorXd> rv(r.data(), nr);
        bread += Js.transpose() * Js;
        const Eigen::VectorXd gs = Js.transpose() * rv;
        meat += gs * gs.transpose();
        for (int i = 1; i < nr; i += kNumChannels) {  // φ1 is the second channel
          ss_phi1 += r[static_cast<std::size_t>(i)] * r[static_cast<std::size_t>(i)] * sigma[1] * sigma[1];
          ++count_phi1;
        }
      }
      res.phi1_rms_deg = std::sqrt(ss_phi1 / static_cast<double>(std::max<std::size_t>(count_phi1, 1))) * kDegPerRad;
      const Eigen::MatrixXd binv = bread.completeOrthogonalDecomposition().pseudoInverse();
      const Eigen::MatrixXd cov = binv * meat * binv;
      res.physical.clear();
      for (int j = 0; j < kP; ++j) {
        const double v = p0[j] * (1 + delta[j]);
        const double se = std::abs(p0[j]) * std::sqrt(std::max(0.0, cov(j, j)));
        res.physical.push_back(make_parameter(kNames[j], kKeys[j], v, se, prior_phys[j], o.max_relative_se));
      }
    } else {
      res.notes.push_back("the output-error refinement did not converge (" + res.solver_report +
                          "): the linear stage's values stand");
    }
  }
  VectorP chosen = prior_phys;
  for (int j = 0; j < kP; ++j) {
    const Parameter& p = res.physical[static_cast<std::size_t>(j)];
    if (p.identified && p.value > 0)
      chosen[j] = p.value;
    else
      res.notes.push_back(p.name + " (" + p.key + ") is not identified from this run: " +
                          (std::isfinite(p.value) ? fmt("%.4g", p.value) + " ± " + fmt("%.2g", p.se)
                                                  : std::string("no value")) +
                          "; the prior's " + fmt("%.4g", p.prior) + " is kept");
  }
  res.params = with_physical(prior, chosen);
  return res;
}

double prediction_error(const SegwayParams& params, const Run& run, std::size_t start, double seconds, const Law& law) {
  const SegwayModel model(params);
  if (start >= run.t.size()) throw std::invalid_argument(run.source + ": the prediction starts after the run's end");
  const double t_end = run.t[start] + seconds;
  if (run.t.back() < t_end - 1e-9)
    throw std::invalid_argument(run.source + ": the run ends before the prediction's " + fmt("%g", seconds) + " s");
  Vector6 x = run.x[start];
  const double u0 = params.motor.u0;
  double u_prev = run.u[start];
  double worst = 0;
  for (std::size_t k = start + 1; k < run.t.size() && run.t[k] <= t_end + 1e-9; ++k) {
    double u = run.u[k];
    if (law) {
      const double excitation = run.u[k] - saturate(law(run.x[k - 1]), u0);
      u = saturate(law(x) + excitation, u0);
    }
    x = step_interval(model, x, u_prev, u, run.t[k] - run.t[k - 1], run.delay_s[k]);
    u_prev = u;
    if (!x.allFinite()) return INFINITY;
    worst = std::max(worst, std::abs(x[1] - run.x[k][1]));
  }
  return worst;
}

}  // namespace segway::identify
