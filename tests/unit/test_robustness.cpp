// One fixed law on plants that are not its model (issue: "Robust to a plant that is not its
// model"): the shipped maxdoa, designed on the paper's values, on every corner of the box of
// ±5 % on m2, c0, b0, c_u, c_v, m1 and the first link's length.
#include <gtest/gtest.h>

#include <algorithm>

#include "studies/robustness.h"
#include "control/law_factory.h"
#include "timed.h"

using namespace segway;

namespace {
ControllerSpec shipped() { return {.law = "maxdoa", .saturate = true}; }  // the shipped config's law (the defaults)

/// Under a sanitizer the box is three parameters (8 corners), in release all seven (128):
/// the same checks, a sixteenth of the simulated time.
std::vector<BoxParameter> box() {
  std::vector<BoxParameter> p = default_box_parameters();
  if (!test::kTimed) p.resize(3);
  return p;
}
}  // namespace

// One study of every corner: its modes, the linear closed loop, the saturated Fig. 4 catch, and
// the basin on a 21x21 screen; the 8 worst corners of the screen are measured again on the
// 41x41 grid, where the full study (segway-analysis robustness, docs/controllers.md) finds its
// worst: 0.902 of the nominal basin.
TEST(Robustness, TheShippedLawHoldsEveryCornerOfTheFivePercentBox) {
  const SegwayModel model{SegwayParams{}};
  const auto law = make_control_law(model, shipped());
  const ControllabilityRegion region = *analyze_controllability(model).region;
  RobustnessOptions o{.fraction = 0.05, .grid = BasinGrid::around(region, 21, 21)};
  o.grid.threads = 2;
  const RobustnessStudy st = study_mismatch_box(model, *law, o, box());
  ASSERT_EQ(st.corners.size(), std::size_t(1) << box().size());
  for (const CornerResult& r : st.corners) {
    SCOPED_TRACE("corner " + std::to_string(r.index) + ": m2 = " + std::to_string(r.plant.m2) +
                 ", c0 = " + std::to_string(r.plant.c0));
    EXPECT_EQ(r.unstable_count, 1);
    EXPECT_LT(r.closed_loop_max_real, -0.3) << "measured before filing: worst -0.40";
    EXPECT_FALSE(r.fell);
    EXPECT_TRUE(r.upright) << "ends at phi1 = " << r.final_phi1_deg << ", phi2 = " << r.final_phi2_deg << " deg";
  }
  // A plant of other parameters is a different plant: the check is not vacuous.
  EXPECT_GT(st.corners[st.worst_closed_loop].closed_loop_max_real, st.nominal.closed_loop_max_real);

  std::vector<const CornerResult*> order;
  for (const auto& r : st.corners) order.push_back(&r);
  std::sort(order.begin(), order.end(), [](auto* a, auto* b) { return a->basin_ratio < b->basin_ratio; });
  order.resize(std::min<std::size_t>(order.size(), test::kTimed ? 8 : 2));
  RobustnessOptions fine = o;
  fine.grid = BasinGrid::around(region, 41, 41);
  fine.grid.threads = 1;
  const CornerResult nominal = study_plant_under_law(model.params(), *law, fine, region);
  ASSERT_GT(nominal.basin_points, 0);
  for (const CornerResult* r : order) {
    const CornerResult f = study_plant_under_law(r->plant, *law, fine, region);
    const double ratio = double(f.basin_points) / nominal.basin_points;
    EXPECT_GE(ratio, 0.9) << "corner " << r->index << ": " << f.basin_points << " of the nominal " << nominal.basin_points;
    EXPECT_LT(ratio, 1.0) << "corner " << r->index << ": the worst corners lose some of the basin";
  }
}
