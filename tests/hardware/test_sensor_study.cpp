// The sensor sweep: the basin through an ideal board against a coarse, noisy one.
#include <gtest/gtest.h>

#include "analysis/controllability.h"
#include "control/law_factory.h"
#include "refusal.h"
#include "studies/sensor_study.h"

namespace segway::hw {
namespace {

struct Fixture {
  SegwayModel model{SegwayParams{}};
  ControllabilityStrip strip = *analyze_controllability(model).strip;
  std::unique_ptr<ControlLaw> law = make_control_law(model, ControllerSpec{});  // maxdoa, saturated
  /// A tiny grid inside the strip (a third of the Fig. 2 window): points a good board catches;
  /// a horizon long enough for the ideal board here, short enough for a unit test; on the line
  /// two scan points, then a coarse bisection.
  SensorSweepOptions options() const {
    return {.wheel_counts_per_rev = {64}, .imu_angle_noise_rad = {0.02}, .rate_noise_per_angle = 10,
            .grid = BasinGrid::around(strip, 3, 3, 0.5), .line_step = 0.3, .line_resolution = 0.05, .line_max = 0.3,
            .loop = {.horizon = 6.0, .bridge = {}}, .seed = 7, .threads = 2};
  }
};

TEST(HwSensorStudy, ACoarseNoisyBoardCatchesStrictlyFewerThanTheIdealOne) {
  Fixture f;
  const SensorSweep s = run_sensor_sweep(f.model, *f.law, f.strip, f.options());
  ASSERT_EQ(s.grid_points, 9);
  ASSERT_EQ(s.cells.size(), 1u);
  const SensorCell& ideal = s.baseline;
  const SensorCell& bad = s.cells[0];
  EXPECT_TRUE(ideal.ideal);
  EXPECT_EQ(bad.wheel_counts_per_rev, 64u);
  EXPECT_EQ(bad.joint_counts_per_rev, 128u);  // 2x the wheel's
  EXPECT_DOUBLE_EQ(bad.imu_rate_noise_rad_s, 0.2);
  // The physics: the ideal board catches most starts of this small window (all inside the
  // strip), the coarse noisy one strictly fewer.
  EXPECT_GE(ideal.caught, 6);
  EXPECT_GE(ideal.caught, bad.caught);
  EXPECT_LT(bad.caught, ideal.caught);
  EXPECT_DOUBLE_EQ(ideal.ratio, 1.0);
  EXPECT_DOUBLE_EQ(bad.ratio, double(bad.caught) / ideal.caught);
  EXPECT_DOUBLE_EQ(bad.fraction, bad.caught / 9.0);
  EXPECT_EQ(bad.caught + bad.fell + bad.timeout + bad.solver_failure, 9);
  // On the line the ideal board reaches the end of the scan, the bad one less far.
  EXPECT_DOUBLE_EQ(ideal.phi1_max(), 0.3);
  EXPECT_LT(bad.phi1_max(), ideal.phi1_max());
}

TEST(HwSensorStudy, IsDeterministicPerSeedAndIndependentOfThreads) {
  Fixture f;
  SensorSweepOptions o = f.options();
  o.grid = BasinGrid::around(f.strip, 2, 2, 0.5);
  o.line_max = o.line_step;  // one scan point each side
  o.loop.horizon = 2.0;
  const SensorSweep a = run_sensor_sweep(f.model, *f.law, f.strip, o);
  o.threads = 1;
  const SensorSweep b = run_sensor_sweep(f.model, *f.law, f.strip, o);
  ASSERT_EQ(a.cells.size(), b.cells.size());
  EXPECT_EQ(a.cells[0].caught, b.cells[0].caught);
  EXPECT_EQ(a.cells[0].fell, b.cells[0].fell);
  EXPECT_EQ(a.cells[0].timeout, b.cells[0].timeout);
  EXPECT_EQ(a.cells[0].phi1_max_pos, b.cells[0].phi1_max_pos);
  EXPECT_EQ(a.cells[0].phi1_max_neg, b.cells[0].phi1_max_neg);
  EXPECT_NE(sweep_run_seed(1, 0), sweep_run_seed(2, 0));
  EXPECT_NE(sweep_run_seed(1, 0), sweep_run_seed(1, 1));
}

TEST(HwSensorStudy, RefusesBadOptionsNamingTheField) {
  Fixture f;
  auto refused = [&](auto edit, const char* field) {
    SensorSweepOptions o = f.options();
    edit(o);
    const std::string what = test::refusal([&] { run_sensor_sweep(f.model, *f.law, f.strip, o); });
    EXPECT_NE(what.find(field), std::string::npos) << field << ": " << what;
  };
  refused([](SensorSweepOptions& o) { o.wheel_counts_per_rev = {}; }, "wheel_counts_per_rev");
  refused([](SensorSweepOptions& o) { o.wheel_counts_per_rev = {0}; }, "wheel_counts_per_rev");
  refused([](SensorSweepOptions& o) { o.imu_angle_noise_rad = {-0.1}; }, "imu_angle_noise_rad");
  refused([](SensorSweepOptions& o) { o.line_step = 0; }, "line_step");
  refused([](SensorSweepOptions& o) { o.loop.horizon = 0; }, "horizon");
}

}  // namespace
}  // namespace segway::hw
