#pragma once
/// @file
/// How the basin shrinks with the board's sensors: the digital loop of run_sensed_loop swept
/// over wheel-encoder resolution × IMU noise, each cell on the same grid of initial states
/// (the Fig. 2 window of basin.h, start_state) and the same noise streams, against the ideal
/// board (the same loop with no imperfection). Pure computation: no I/O.

#include <cstdint>
#include <functional>
#include <vector>

#include "studies/basin.h"
#include "studies/sensed_loop.h"

namespace segway::hw {

struct SensorSweepOptions {
  /// Wheel (motor) encoder counts per wheel revolution, one sweep axis.
  std::vector<std::uint32_t> wheel_counts_per_rev = {256, 1024, 4096, 16384};
  /// The joint encoder has joint_factor × the wheel's counts (not a separate axis), unless
  /// joint_counts_per_rev is set (> 0): then every cell has that joint encoder (to tell the
  /// two encoders' effects apart).
  std::uint32_t joint_factor = 2;
  std::uint32_t joint_counts_per_rev = 0;
  /// IMU angle noise σ [rad], the other axis; the rate noise σ is rate_noise_per_angle × it [rad/s].
  std::vector<double> imu_angle_noise_rad = {0, 0.001, 0.003, 0.01};
  double rate_noise_per_angle = 10;  ///< [1/s]
  /// The ideal board's encoders: 2^24 counts per revolution (0.37 µrad; the protocol's i32
  /// counts then reach ±128 revolutions) and no IMU noise or bias. The protocol's µrad
  /// rounding of the IMU and the bridge's rate estimation stay: the same loop, no imperfection.
  std::uint32_t ideal_counts_per_rev = 1u << 24;
  double supply_v = 24;  ///< the driver's limit = the model's u0 (ideal driver: no PWM steps)

  /// The fixed grid of initial states (0, φ1, 0, 0, ω1, 0); horizon and fall angle are the
  /// loop's. Every cell and the baseline run the same points.
  BasinGrid grid;
  /// The Fig. 2 line (ω1 = 0, other states zero): from upright outwards in steps of
  /// line_step on each side up to line_max; the gap between the last caught and the first
  /// missed start is bisected down to line_resolution [rad].
  double line_step = 0.0349065850398866;         ///< 2°
  double line_resolution = 0.00218166156499291;  ///< 0.125°
  double line_max = 0.8;                          ///< [rad]

  SensedLoopOptions loop;
  SimulatorOptions sim = {.rtol = 1e-7, .atol = 1e-9};
  /// Noise streams: grid point i (and line run i) of every cell uses the board seed
  /// mix(seed, i), so the cells differ only by their imperfections (common random numbers).
  std::uint64_t seed = 1;
  int threads = 1;
};

/// One board: its imperfections and what it caught.
struct SensorCell {
  bool ideal = false;
  std::uint32_t wheel_counts_per_rev = 0, joint_counts_per_rev = 0;
  double imu_angle_noise_rad = 0, imu_rate_noise_rad_s = 0;
  int caught = 0;              ///< grid points whose true state entered the success set
  int caught_inside_strip = 0;
  int fell = 0, timeout = 0, solver_failure = 0;
  double fraction = 0;         ///< caught / grid points
  double ratio = 0;            ///< caught / the ideal board's caught (1 for the baseline)
  double phi1_max_pos = 0;     ///< largest φ1 > 0 caught on the line, every scanned start below it caught [rad]
  double phi1_max_neg = 0;     ///< the same for φ1 < 0, as a magnitude [rad]
  double phi1_max() const { return phi1_max_pos < phi1_max_neg ? phi1_max_pos : phi1_max_neg; }
  int runs = 0;                ///< loop runs this cell took (grid + line)
};

struct SensorSweep {
  int grid_points = 0, inside_strip = 0;
  SensorCell baseline;
  std::vector<SensorCell> cells;  ///< wheel resolution outer, IMU noise inner
};

/// Called after the baseline and after each cell: (that cell, cells done, total incl. baseline).
using SensorSweepProgress = std::function<void(const SensorCell&, int done, int total)>;

/// The board seed of run i for the sweep seed (splitmix64 of both).
std::uint64_t sweep_run_seed(std::uint64_t seed, std::uint64_t run);

/// Runs one board (its imperfections apart from the seed) over the options' grid and line.
/// @throws std::invalid_argument on bad options or imperfections.
SensorCell run_sensor_cell(const SegwayModel& model, const ControlLaw& law, const SuccessSet& success,
                           const ControllabilityStrip& strip, const BoardImperfections& board,
                           const SensorSweepOptions& options);

/// The baseline, then every (wheel resolution, IMU noise) cell; ratios against the baseline.
/// @throws std::invalid_argument naming the field (empty axis, zero counts, negative noise, …).
SensorSweep run_sensor_sweep(const SegwayModel& model, const ControlLaw& law, const ControllabilityStrip& strip,
                             const SensorSweepOptions& options, const SensorSweepProgress& progress = {});

}  // namespace segway::hw
