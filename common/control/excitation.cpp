#include "control/excitation.h"

#include <cmath>
#include <stdexcept>

namespace segway {

std::uint64_t splitmix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

ExcitationSpec::Kind parse_excitation_kind(const std::string& name) {
  if (name == "chirp") return ExcitationSpec::Kind::kChirp;
  if (name == "prbs") return ExcitationSpec::Kind::kPrbs;
  if (name == "none") return ExcitationSpec::Kind::kNone;
  throw std::invalid_argument("excitation '" + name + "': one of chirp, prbs, none");
}

const char* excitation_kind_name(ExcitationSpec::Kind kind) {
  using enum ExcitationSpec::Kind;
  return kind == kChirp ? "chirp" : kind == kPrbs ? "prbs" : "none";
}

void validate(const ExcitationSpec& s, double u0) {
  auto fail = [](const std::string& what) { throw std::invalid_argument("excitation: " + what); };
  if (s.kind == ExcitationSpec::Kind::kNone) return;
  if (!(s.amplitude > 0) || s.amplitude > u0)
    fail("the amplitude must be in (0, u0 = " + std::to_string(u0) + "] V (got " + std::to_string(s.amplitude) + ")");
  if (!(s.f0 > 0) || !(s.f1 > s.f0) || !std::isfinite(s.f1)) fail("the chirp's frequencies must be 0 < f0 < f1");
  if (!(s.sweep_s > 0) || !std::isfinite(s.sweep_s)) fail("the chirp's sweep must be > 0 s");
  if (!(s.prbs_hold_s > 0) || !std::isfinite(s.prbs_hold_s)) fail("the PRBS hold must be > 0 s");
  if (!(s.duration_s >= 0) || !std::isfinite(s.duration_s)) fail("the duration must be >= 0 s (0: throughout)");
  if (!(s.margin > 0) || s.margin > 1) fail("the margin must be in (0, 1] (got " + std::to_string(s.margin) + ")");
}

Excitation::Excitation(const ExcitationSpec& spec, double u0, std::optional<ControllabilityRegion> region)
    : spec_(spec), region_(std::move(region)) {
  validate(spec_, u0);
}

double Excitation::voltage(double t, const Vector6& x) noexcept {
  if (spec_.kind == ExcitationSpec::Kind::kNone || !std::isfinite(t)) return 0.0;
  if (!started_ || t < t0_) {  // the first state, or a plant restarted from its time 0
    started_ = true;
    t0_ = t;
  }
  const double tau = t - t0_;
  if (spec_.duration_s > 0 && tau >= spec_.duration_s) return 0.0;
  if (region_) {
    const double m = region_->margin(x);
    if (m > max_margin_.load(std::memory_order_relaxed)) max_margin_.store(m, std::memory_order_relaxed);
    if (m >= spec_.margin) off_ = true;
    else if (m < 0.8 * spec_.margin) off_ = false;
  }
  if (off_) {
    held_off_.fetch_add(1, std::memory_order_relaxed);
    return 0.0;
  }
  excited_.fetch_add(1, std::memory_order_relaxed);
  if (spec_.kind == ExcitationSpec::Kind::kChirp) {
    const double s = std::fmod(tau, spec_.sweep_s);
    const double phase = spec_.f0 * s + (spec_.f1 - spec_.f0) * s * s / (2 * spec_.sweep_s);
    return spec_.amplitude * std::sin(2 * M_PI * phase);
  }
  // A hold ends on a period's tick: 0.12 s / 0.04 s is 2.9999999 in floating point.
  const auto i = static_cast<std::uint64_t>(tau / spec_.prbs_hold_s + 1e-6);
  return (splitmix64(spec_.seed ^ (i * 0x2545F4914F6CDD1DULL)) & 1) ? spec_.amplitude : -spec_.amplitude;
}

}  // namespace segway
