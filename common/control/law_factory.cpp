#include "control/law_factory.h"

#include <array>
#include <cstdio>
#include <stdexcept>

#include "analysis/controllability.h"
#include "control/lqr.h"
#include "control/maxdoa.h"
#include "control/pole_placement.h"
#include "control/two_mode_law.h"

namespace segway {
namespace {
constexpr std::array<std::string_view, 3> kLaws = {"pole_placement", "lqr", "maxdoa"};

Eigen::Matrix<double, 1, 6> pole_placement_gain(const LinearModel& lin, const PolePlacementSpec& p) {
  if (p.poles.empty()) return place_poles_at(lin, p.lambda0);
  return place_poles(lin, Eigen::Map<const Eigen::VectorXcd>(p.poles.data(), Eigen::Index(p.poles.size())));
}

Eigen::Matrix<double, 1, 6> lqr_gain(const LinearModel& lin, const LqrSpec& s) {
  return linear_quadratic_regulator(lin, Eigen::Map<const Vector6>(s.q.data()).asDiagonal().toDenseMatrix(), s.r).K;
}

/// maxdoa for the plant's unstable modes: the strip's law for one, its two-mode form for two.
std::unique_ptr<ControlLaw> maxdoa_law(const SegwayModel& model, const LinearModel& lin, const ControllerSpec& spec) {
  const ControllabilityAnalysis a = analyze_controllability(model);
  const double u0 = model.params().motor.u0;
  if (a.strip) return std::make_unique<MaxDoaLaw>(lin, *a.strip, u0, spec.maxdoa, spec.saturate);
  if (a.unstable_count == 2) return std::make_unique<TwoModeLaw>(lin, u0, spec.maxdoa, spec.saturate);
  throw std::domain_error("maxdoa: designed for one or two unstable modes: " + a.reason);
}
}  // namespace

std::span<const std::string_view> known_laws() { return kLaws; }

std::string canonical_law_name(std::string_view name) {
  if (name == "pole") return "pole_placement";
  for (const auto n : kLaws)
    if (n == name) return std::string(n);
  std::string known;
  for (const auto n : kLaws) known += (known.empty() ? "" : ", ") + std::string(n);
  throw std::invalid_argument("unknown law '" + std::string(name) + "' (known: " + known + ")");
}

std::unique_ptr<ControlLaw> make_control_law(const SegwayModel& model, const ControllerSpec& spec) {
  const std::string law = canonical_law_name(spec.law);
  const LinearModel lin = linearize(model);
  const double u0 = model.params().motor.u0;
  if (law == "pole_placement")
    return std::make_unique<LinearStateFeedback>(pole_placement_gain(lin, spec.pole_placement), u0, spec.saturate);
  if (law == "lqr") return std::make_unique<LinearStateFeedback>(lqr_gain(lin, spec.lqr), u0, spec.saturate);
  return maxdoa_law(model, lin, spec);
}

ControllerSpec pole_placement_spec(double lambda0, bool saturate) {
  ControllerSpec s;
  s.law = "pole_placement";
  s.saturate = saturate;
  s.pole_placement.lambda0 = lambda0;
  return s;
}

Eigen::Matrix<double, 1, 6> linear_gain(const ControlLaw& law, double step) {
  Eigen::Matrix<double, 1, 6> K;
  for (int i = 0; i < 6; ++i) {
    Vector6 x = Vector6::Zero();
    x[i] = step;
    const double up = law.voltage(x);
    x[i] = -step;
    K[i] = -(up - law.voltage(x)) / (2 * step);
  }
  return K;
}

std::string describe_law(const SegwayModel& model, const ControllerSpec& spec) {
  const std::string law = canonical_law_name(spec.law);
  char buf[512];
  const auto K = linear_gain(*make_control_law(model, spec));
  const char* sat = spec.saturate ? "saturated to |u| <= u0" : "not saturated";
  if (law == "pole_placement") {
    if (spec.pole_placement.poles.empty())
      std::snprintf(buf, sizeof buf, "pole placement, all six poles at -%g 1/s, %s", spec.pole_placement.lambda0, sat);
    else
      std::snprintf(buf, sizeof buf, "pole placement at the six configured poles, %s", sat);
  } else if (law == "lqr") {
    const auto& q = spec.lqr.q;
    std::snprintf(buf, sizeof buf, "LQR, Q = diag(%g, %g, %g, %g, %g, %g), r = %g, %s", q[0], q[1], q[2], q[3], q[4],
                  q[5], spec.lqr.r, sat);
  } else {
    if (analyze_controllability(model).unstable_count == 2)
      std::snprintf(buf, sizeof buf,
                    "maxdoa (bounded-voltage modal law, two unstable modes): unstable modes to -%g and -%g 1/s near "
                    "upright, caught far from it by the minimum-energy gain with its slower rate at -%g 1/s, wheel "
                    "mode to -%g 1/s with %g of u0, %s",
                    spec.maxdoa.unstable_rate, 0.5 * spec.maxdoa.unstable_rate, spec.maxdoa.catch_rate,
                    spec.maxdoa.wheel_rate, spec.maxdoa.wheel_authority, sat);
    else
      std::snprintf(buf, sizeof buf,
                    "maxdoa (bounded-voltage modal law): unstable mode to -%g 1/s, wheel mode to -%g 1/s with %g of u0, %s",
                    spec.maxdoa.unstable_rate, spec.maxdoa.wheel_rate, spec.maxdoa.wheel_authority, sat);
  }
  char gains[256];
  std::snprintf(gains, sizeof gains, "; K at upright = [%.4g %.4g %.4g %.4g %.4g %.4g]", K[0], K[1], K[2], K[3], K[4],
                K[5]);
  return std::string(buf) + gains;
}

}  // namespace segway
