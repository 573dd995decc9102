#pragma once
/// @file
/// The plant's parameters from a recorded closed-loop run (docs/controllers.md,
/// "Identification"; docs/hardware.md, "Bring-up").
///
/// What is known and what is fitted. The equations of motion (7) are homogeneous in the
/// model's coefficients: scaling every mass, inertia, stiffness and motor constant by one
/// factor leaves every trajectory unchanged, so a run alone fixes none of them. The scale comes
/// from what a board engineer measures directly: the wheel (M, R, ρ) and the first link (m1,
/// ρ1, r1, l) from a scale and a drawing, and g. What no file holds is fitted: the rider (m2,
/// r2, ρ2), the joint (c0, b0) and the motor (c_u, c_v). With the known part moved to the right,
/// (7) is linear in the seven base parameters
///     π = (m2, m2·r2, m2·(ρ2² + r2²), c0, b0, c_u, c_v),
/// from which follow the model's combinations a00 … a22 and the gravity terms k1 = a01·g/R,
/// k2 = a02·g/R (eq. 14), each with its standard error.
///
/// Two stages. (1) Linear least squares of π on each period's midpoint equation (ω' from the
/// difference of consecutive states, the state at the midpoint, the voltage the period held),
/// every column filtered by one zero-phase low-pass so that the noise of the differences
/// leaves it. (2) An output-error refinement with Ceres: the nonlinear model integrated over
/// short segments of the run from each segment's recorded first state, under the recorded
/// voltage, fitted to the recorded states. The first stage is biased where the states are
/// noisy (the noise enters its regressor); the second is not, and starts from the first.
///
/// Pure math: no file I/O (the run's files are read by segway-analysis identify).

#include <functional>
#include <string>
#include <vector>

#include "model/segway_model.h"

namespace segway::identify {

/// A recorded run: the state at each sample and the voltage the plant held over the period
/// that ends there (segway-plant's telemetry row and the state's applied_voltage both are
/// this). delay_s[k] is when, after t[k-1], that voltage took over from the one before (the
/// round trip; 0 in lockstep, where the period holds one voltage throughout).
struct Run {
  std::string source;
  std::vector<double> t;
  std::vector<Vector6> x;
  std::vector<double> u;
  std::vector<double> delay_s;
  /// Every state of the run is here (a recording's seqs without a gap, or a telemetry whose
  /// plant dropped no row): a long step is then the loop's overrun, never lost samples.
  bool complete = false;
};

struct Options {
  double min_seconds = 5.0;      ///< a shorter run is refused
  double min_voltage_std = 0.2;  ///< [V] a voltage that varies less is no excitation
  double cutoff_hz = 20.0;       ///< the stage-1 filter (≤ 0: none)
  bool refine = true;            ///< run stage 2
  double segment_seconds = 0.3;  ///< stage 2's segments
  double max_relative_se = 0.1;  ///< a larger standard error (relative) is "not identified"
};

/// Refuses a run that cannot be identified, saying what is wrong: fewer samples than
/// options.min_seconds, unequal lengths, a non-finite value (its sample and column), time
/// not increasing or a gap (unless run.complete, a step of more than 50 periods: lost rows; a
/// shorter one, or any in a complete run, is a loop that overran: identify() leaves it out), a
/// voltage that does
/// not vary (no excitation).
/// @throws std::invalid_argument
void check(const Run& run, const Options& options);

struct Parameter {
  std::string name;   ///< "m2", "a01", "k1", ...
  std::string key;    ///< its config key, for a physical parameter ("" for a combination)
  double value = 0;
  double se = 0;      ///< standard error
  double prior = 0;   ///< the prior's (the config's) value
  bool identified = false;  ///< finite and se ≤ max_relative_se · |value|
};

struct Result {
  std::size_t samples = 0;
  double seconds = 0;
  double period = 0;
  std::vector<Parameter> base;      ///< stage 1: π and the model's combinations a00…a22, k1, k2
  std::vector<Parameter> linear;    ///< stage 1's physical parameters
  std::vector<Parameter> physical;  ///< stage 2's (stage 1's when not refined)
  SegwayParams params;              ///< the prior with every identified physical parameter
  double equation_rms = 0;          ///< stage 1's residual [N·m], weighted rows
  bool refined = false;
  int iterations = 0;
  double phi1_rms_deg = 0;          ///< stage 2: rms of φ1's error over the segments [deg]
  std::string solver_report;        ///< Ceres's brief report
  std::vector<std::string> notes;   ///< what is not identifiable from this run, and why
};

/// Both stages (stage 2 when options.refine). The prior gives the known parameters and the
/// names' reference values.
/// @throws std::invalid_argument from check(), or when the fit is singular (naming the
/// parameters the run does not excite).
Result identify(const Run& run, const SegwayParams& prior, const Options& options = {});

/// A law for prediction: the voltage at a state (before the bound).
using Law = std::function<double(const Vector6&)>;

/// The model's free run over a recorded run from sample `start`, `seconds` long: open loop
/// under the recorded voltages, or, with a law, closed loop with the recorded excitation
/// (u − law(x) of the record) added to the law's voltage of the predicted state, under the
/// bound u0. Returns the largest |φ1 error| [rad].
/// @throws std::invalid_argument when the run is shorter than start + seconds.
double prediction_error(const SegwayParams& params, const Run& run, std::size_t start, double seconds,
                        const Law& law = {});

}  // namespace segway::identify
