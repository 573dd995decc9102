#include "studies/domain_search.h"

#include <stdexcept>

#include "control/drive.h"
#include "control/law_factory.h"

namespace segway {

ControllabilityRegion region_or_throw(const SegwayModel& model) {
  const auto ca = analyze_controllability(model);
  if (!ca.region) throw std::runtime_error("no null-controllable region: " + ca.region_reason);
  return *ca.region;
}

namespace {
/// A law tracking a steady motion, owning the unsaturated law it wraps.
class MovingLaw final : public ControlLaw {
 public:
  MovingLaw(std::unique_ptr<ControlLaw> inner, const SteadyMotion& m, double u0)
      : inner_(std::move(inner)), law_(*inner_, m, u0) {}
  double voltage(const Vector6& x) const noexcept override { return law_.voltage(x); }

 private:
  std::unique_ptr<ControlLaw> inner_;
  SteadyMotionLaw law_;
};
}  // namespace

std::unique_ptr<ControlLaw> tracking_law(const SegwayModel& model, ControllerSpec spec, const SteadyMotion& motion) {
  if (motion.speed == 0) return make_control_law(model, spec);
  const bool saturate = spec.saturate;
  spec.saturate = false;
  auto inner = make_control_law(model, spec);
  if (!saturate) return inner;
  return std::make_unique<MovingLaw>(std::move(inner), motion, model.params().motor.u0);
}

std::vector<std::unique_ptr<ControlLaw>> domain_finishers(const SegwayModel& model, const ControllerSpec& base,
                                                          const SteadyMotion& motion, const LeftOut& left_out) {
  std::vector<std::unique_ptr<ControlLaw>> laws;
  ControllerSpec s = base;
  s.saturate = true;
  // A law that cannot be designed for this plant (maxdoa with two unstable modes) is left out.
  auto add = [&](const ControllerSpec& spec) {
    try {
      laws.push_back(tracking_law(model, spec, motion));
    } catch (const std::domain_error& e) {
      if (left_out) left_out(spec.law, e.what());
    }
  };
  for (const char* law : {"maxdoa", "lqr"}) {
    s.law = law;
    add(s);
  }
  add(pole_placement_spec(2.0));
  if (laws.empty()) throw std::runtime_error("domain: no finishing law can be designed for this plant");
  return laws;
}

DomainMap compute_domain_for(const SegwayModel& model, const ControllerSpec& base, const ControllabilityRegion& region,
                             const BasinGrid& g, const Progress& progress, const SteadyMotion& motion,
                             const LeftOut& left_out) {
  const auto laws = domain_finishers(model, base, motion, left_out);
  std::vector<const ControlLaw*> finishers;
  for (const auto& l : laws) finishers.push_back(l.get());
  return compute_domain(model, finishers, region, g, {}, {.rtol = 1e-7, .atol = 1e-9}, progress);
}

}  // namespace segway
