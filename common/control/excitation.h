#pragma once
/// @file
/// A known voltage added to the law's for an identification run (segway-controller --excite;
/// docs/hardware.md, "Bring-up"): a chirp or a PRBS, as a function of the plant's time, held
/// off while the state is beyond a margin of the controllability region (the law alone then
/// brings it back; the supervisor's SAFE_STOP is for what the law cannot). Pure, of bounded
/// time and allocation-free per call: it runs on the control path.

#include <atomic>
#include <cstdint>
#include <optional>
#include <string>

#include "analysis/controllability.h"

namespace segway {

/// SplitMix64's mix: a well-spread function of z, for draws without a generator's state (the
/// PRBS level of a hold interval, the sensor study's per-run seeds).
std::uint64_t splitmix64(std::uint64_t z);

struct ExcitationSpec {
  enum class Kind : std::uint8_t { kNone, kChirp, kPrbs } kind = Kind::kNone;
  double amplitude = 0;     ///< [V]
  double f0 = 0.2, f1 = 6;  ///< chirp: from f0 to f1 [Hz] over sweep_s, then again
  double sweep_s = 20;
  double prbs_hold_s = 0.04;  ///< PRBS: each level held this long
  std::uint64_t seed = 1;     ///< PRBS: its sequence
  double duration_s = 0;      ///< excite this long from the first state, then stop (0: throughout)
  /// Off while the region's margin of the state (1 = its edge) is at or above this, back on
  /// once it is below 0.8 of it.
  double margin = 0.5;
};

/// "chirp" | "prbs" | "none".
/// @throws std::invalid_argument naming the kinds there are.
ExcitationSpec::Kind parse_excitation_kind(const std::string& name);
const char* excitation_kind_name(ExcitationSpec::Kind kind);

/// Refuses an amplitude not in (0, u0] (for chirp and prbs), frequencies not 0 < f0 < f1, a
/// sweep or hold ≤ 0, a margin not in (0, 1]. @throws std::invalid_argument naming which.
void validate(const ExcitationSpec& spec, double u0);

class Excitation {
 public:
  /// region: the controllability region of the controller's model (none: no margin check).
  /// @throws std::invalid_argument (see validate()).
  Excitation(const ExcitationSpec& spec, double u0, std::optional<ControllabilityRegion> region);

  /// The voltage to add at plant time t for state x (0 when held off, or before the first call's t).
  /// One thread (the control path's).
  double voltage(double t, const Vector6& x) noexcept;

  const ExcitationSpec& spec() const noexcept { return spec_; }
  /// Read from any thread (relaxed atomics: a summary reads them while the loop may still run).
  std::uint64_t excited() const noexcept { return excited_.load(std::memory_order_relaxed); }  ///< calls that added a voltage
  std::uint64_t held_off() const noexcept { return held_off_.load(std::memory_order_relaxed); }  ///< calls beyond the margin
  double max_margin() const noexcept { return max_margin_.load(std::memory_order_relaxed); }  ///< the largest margin seen

 private:
  ExcitationSpec spec_;
  std::optional<ControllabilityRegion> region_;
  bool started_ = false, off_ = false;
  double t0_ = 0;
  std::atomic<std::uint64_t> excited_{0}, held_off_{0};
  std::atomic<double> max_margin_{0};
};

}  // namespace segway
