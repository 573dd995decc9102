// The offline loop through the board's sensors and driver.
#include <gtest/gtest.h>

#include "control/law_factory.h"
#include "states.h"
#include "studies/sensed_loop.h"

namespace segway::hw {
namespace {

struct Fixture {
  SegwayModel model{SegwayParams{}};
  std::unique_ptr<ControlLaw> law = make_control_law(model, pole_placement_spec(3.0, true));
  SuccessSet success = make_success_set(model, *law);
  Simulator sim{model, SimulatorOptions{.rtol = 1e-7, .atol = 1e-9}};
};

TEST(HwSensedLoop, AFineBoardCatchesWhatTheIdealLoopCatches) {
  Fixture f;
  const Vector6 x0 = test::lean(0.1, 0.0);
  double t_ideal = 0;
  ASSERT_EQ(simulate_to_success(f.sim, *f.law, f.success, x0, 20.0, 1.5707963267948966, &t_ideal),
            BasinResult::kSuccess);
  BoardModel fine({.wheel_counts_per_rev = 1u << 20, .joint_counts_per_rev = 1u << 20}, 1);
  const SensedLoopResult r = run_sensed_loop(f.sim, *f.law, f.success, fine, x0);
  EXPECT_EQ(r.result, BasinResult::kSuccess);
  EXPECT_NEAR(r.time, t_ideal, 0.25 * t_ideal + 0.05);  // sampled and estimated, but close
  EXPECT_LE(r.max_abs_u, 24.0 + 1e-9);
}

TEST(HwSensedLoop, CoarseEncodersAndANoisyImuLoseTheSameStart) {
  Fixture f;
  const Vector6 x0 = test::lean(0.1, 0.0);
  BoardModel bad({.wheel_counts_per_rev = 8, .joint_counts_per_rev = 8, .imu_angle_noise_rad = 0.1,
                  .imu_rate_noise_rad_s = 2.0},
                 1);
  const SensedLoopResult r = run_sensed_loop(f.sim, *f.law, f.success, bad, x0, {.horizon = 5.0, .bridge = {}});
  EXPECT_NE(r.result, BasinResult::kSuccess);
}

TEST(HwSensedLoop, IsDeterministicPerSeed) {
  Fixture f;
  const BoardImperfections imp{.imu_angle_noise_rad = 0.002, .imu_rate_noise_rad_s = 0.02, .pwm_steps = 256};
  BoardModel a(imp, 5), b(imp, 5);
  const Vector6 x0 = test::lean(0.08, 0.1);
  const auto ra = run_sensed_loop(f.sim, *f.law, f.success, a, x0);
  const auto rb = run_sensed_loop(f.sim, *f.law, f.success, b, x0);
  EXPECT_EQ(ra.result, rb.result);
  EXPECT_EQ(ra.time, rb.time);
  EXPECT_EQ(ra.max_abs_phi1, rb.max_abs_phi1);
}

}  // namespace
}  // namespace segway::hw
