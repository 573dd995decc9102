#pragma once
/// @file
/// One fixed law on plants that are not its model: the corners of a box of relative errors on
/// the parameters that a real machine gets wrong (the rider's mass, the joint, the motor, the
/// lower link). For each corner, the plant's own unstable modes, the linear closed loop of the
/// law's gain on the plant's linearisation, the saturated Fig. 4 catch on the nonlinear plant
/// (does it end upright, or on a tilted equilibrium?), and the basin on a grid as a fraction of
/// the basin on the model itself (docs/controllers.md, "Robust to a plant that is not its model").

#include <vector>

#include "model/parameter_box.h"
#include "studies/basin.h"
#include "control/control_law.h"

namespace segway {

struct RobustnessOptions {
  double fraction = 0.05;     ///< each parameter at (1 ± fraction) × its nominal value
  double period = 1e-3;       ///< the sampled loop's period for the Fig. 4 catch [s]
  double duration = 15.0;     ///< how long the Fig. 4 catch runs [s]
  double upright_deg = 0.5;   ///< "no tilted equilibrium": |φ1|, |φ2| below this at the end
  bool basin = true;          ///< also the basin on `grid`
  BasinGrid grid{};           ///< its window (the nominal region's) and size
};

struct CornerResult {
  int index = 0;               ///< bit k set: parameter k at (1 + fraction), else (1 − fraction)
  SegwayParams plant;
  int unstable_count = 0;      ///< of the plant's linearisation
  double closed_loop_max_real = 0;  ///< max Re λ(A_p − B_p K), K the law's gain at upright [1/s]
  bool fell = false;           ///< the Fig. 4 catch: a link passed horizontal
  bool solver_failure = false;
  double final_phi1_deg = 0, final_phi2_deg = 0, max_abs_phi1_deg = 0;
  bool upright = false;        ///< not fallen and |φ1|, |φ2| < upright_deg at the end
  int basin_points = -1;       ///< grid points caught (-1: not computed)
  double basin_ratio = 0;      ///< basin_points / the nominal plant's (0 where the loop is not stable)
};

struct RobustnessStudy {
  CornerResult nominal;              ///< the model itself (index -1)
  std::vector<CornerResult> corners;  ///< 2^parameters corners
  /// The worst corner by each measure (indices into corners).
  std::size_t worst_closed_loop = 0, worst_basin = 0, worst_final_tilt = 0;
};

/// Runs the law (designed on `model`, as the controller service designs it) on every corner.
/// Runs the corners on options.grid.threads threads. `progress` as compute_basin's, in corners.
RobustnessStudy study_mismatch_box(const SegwayModel& model, const ControlLaw& law, const RobustnessOptions& options,
                                   const std::vector<BoxParameter>& parameters = default_box_parameters(),
                                   const Progress& progress = {});

/// One plant: the same measures (exposed for one-off checks and tests).
CornerResult study_plant_under_law(const SegwayParams& plant, const ControlLaw& law, const RobustnessOptions& options,
                                   const ControllabilityRegion& grid_region);

}  // namespace segway
