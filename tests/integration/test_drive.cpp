// Driving at a commanded speed in the real three-process loop with segway-drive writing the
// setpoint (issue: stabilization of motion). The nonlinear plant, the paper's values.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "fault_support.h"
#include "timed.h"
#include "loop_fixture.h"
#include "model/segway_model.h"

using namespace segway::test;
using nlohmann::json;
using segway::kDegPerRad;

namespace {

constexpr double kR = 0.2;  // the paper's wheel radius [m]: x_O = −R·φ0, v = −R·ω0

struct DriveRun {
  json plant, controller, supervisor, drive;
  std::vector<std::vector<double>> rows;  // t, phi0..2, omega0..2, u, rtt_us, flags
  double drive_start_t = NAN;             // plant time at which the drive's clock started [s]
  double drive_end_t = NAN;               // ... and at which it stopped writing [s]
};

/// The loop from upright for `seconds`; segway-drive with drive_args starts once the loop runs.
/// kill_after_s > 0: the drive is killed (SIGKILL) that long after it started.
DriveRun run_drive(const std::string& name, int domain, const std::vector<std::string>& drive_args, const std::string& seconds,
                   double kill_after_s = 0) {
  Loop loop(name, domain, initial_lean(0));
  EXPECT_TRUE(loop.start_running(seconds)) << loop.log("plant");
  auto drive = std::make_unique<Process>(loop.args(SEGWAY_DRIVE_BIN, "drive", drive_args), loop.path("drive.log"));
  if (kill_after_s > 0) {
    // The drive's clock starts when it matched the controller: wait for that, then the time.
    for (int i = 0; i < 500 && !loop.read_events_contain("drive", "drive_start"); ++i) sleep_ms(10);
    sleep_ms(static_cast<int>(kill_after_s * 1000));
    drive->signal(SIGKILL);
    drive->wait(5);
  }
  const int rc = loop.plant->wait(120);
  if (kill_after_s <= 0) EXPECT_EQ(drive->wait(30), 0) << loop.log("drive");
  loop.stop_peers();
  EXPECT_EQ(rc, 0) << loop.log("plant");
  DriveRun r{.plant = loop.summary("plant"), .controller = loop.summary("controller"),
             .supervisor = loop.summary("supervisor"), .drive = kill_after_s <= 0 ? loop.summary("drive") : json(),
             .rows = read_csv(loop.path("telemetry.csv"))};
  const std::int64_t t0 = loop.loop_start_ns();
  for (const auto& e : loop.events("drive")) {
    if (e["event"] == "drive_start") r.drive_start_t = double(e["mono_ns"].get<std::int64_t>() - t0) * 1e-9;
    if (e["event"] == "drive_end") r.drive_end_t = double(e["mono_ns"].get<std::int64_t>() - t0) * 1e-9;
  }
  return r;
}

double speed_of(const std::vector<double>& row) { return -kR * row[4]; }
double position_of(const std::vector<double>& row) { return -kR * row[1]; }

}  // namespace

TEST(Drive, ACruiseAt1MsFromRestHoldsItsSpeedUprightAndStopsWhereTheProfilePutsIt) {
  // 0 → 1 m/s in 2 s, 6 s of cruise, 2 s to stop: 8 m. Then 4 s more to settle.
  const DriveRun r = run_drive("drive_cruise", domains::kDriveCruise, {"--profile", "0:0,2:1.0,8:1.0,10:0", "--hold", "1"}, "16");
  ASSERT_TRUE(std::isfinite(r.drive_start_t)) << "the drive never started";
  ASSERT_FALSE(r.rows.empty());
  EXPECT_FALSE(r.plant["safe_stop"].get<bool>()) << r.plant.dump(2);
  EXPECT_FALSE(r.plant["fell"].get<bool>());
  // The margin is the absolute state's (the region is one set of states at every speed): at
  // 1 m/s the steady motion itself sits at u*/u0 = 0.42 of the way to the strip's edge.
  const double max_margin = r.supervisor["max_margin"].get<double>();
  std::printf("supervisor: max margin %.3f (the steady motion at 1 m/s: %.3f)\n", max_margin, 10.0 / 24.0);
  EXPECT_GT(max_margin, 0.40) << "the supervisor saw the moving state's margin";
  EXPECT_LT(max_margin, 0.8) << "never near the edge: never DEGRADED for the margin";
  EXPECT_EQ(r.controller["drive"]["clips"].get<int>(), 0) << "1 m/s is inside the envelope";
  EXPECT_EQ(r.controller["drive"]["setpoints_lost"].get<int>(), 0) << "the drive ended at rest: no stop was needed";
  EXPECT_EQ(r.controller["drive"]["setpoint_streams_ended"].get<int>(), 1);
  EXPECT_EQ(r.drive["setpoints_written"].get<int>() > 500, true) << r.drive.dump(2);
  // Steady cruise: profile time 5.5-8 s. The ramp sets the links ringing in the spring's mode,
  // which maxdoa leaves where the plant has it; that settles about 3 s after the ramp's end
  // (docs/controllers.md, "Driving").
  double worst_speed = 0, worst_tilt = 0, mean = 0;
  int n = 0;
  for (const auto& row : r.rows) {
    const double tp = row[0] - r.drive_start_t;
    if (tp < 5.5 || tp > 8.0) continue;
    worst_speed = std::max(worst_speed, std::abs(speed_of(row) - 1.0));
    worst_tilt = std::max({worst_tilt, std::abs(row[2]), std::abs(row[3])});
    mean += speed_of(row);
    ++n;
  }
  ASSERT_GT(n, 1000) << "too few states in the cruise window";
  mean /= n;
  // The end: where the profile put it (8 m from the start, which was at x_O = 0).
  const double end_position = position_of(r.rows.back()), end_speed = speed_of(r.rows.back());
  double peak_u = 0;
  for (const auto& row : r.rows) peak_u = std::max(peak_u, std::abs(row[7]));
  std::printf("cruise: mean %.4f m/s, worst |v - 1| %.4f m/s, worst tilt %.3f deg; end at %.3f m (profile 8 m), "
              "%.4f m/s; peak |u| %.2f V\n",
              mean, worst_speed, worst_tilt * kDegPerRad, end_position, end_speed, peak_u);
  if (kTimed) {
    EXPECT_LE(worst_speed, 0.02) << "the speed within 2 % of the setpoint in steady cruise";
    EXPECT_LE(worst_tilt * kDegPerRad, 0.5) << "the links within 0.5 deg of upright";
  } else {
    EXPECT_LE(std::abs(mean - 1.0), 0.02) << "the mean cruise speed within 2 %";
  }
  // The reference integrates the setpoint over plant time, the setpoint follows the drive's
  // clock: a sanitizer's slowed loop lets the two drift, so the bound is the release build's.
  EXPECT_NEAR(end_position, 8.0, kTimed ? 0.5 : 1.5) << "the stop within 0.5 m of where the profile puts it";
  EXPECT_LT(std::abs(end_speed), 0.05) << "at rest at the end";
}

TEST(Drive, ASetpointBeyondTheEnvelopeIsClippedAndALostOneBringsAControlledStop) {
  // 3 m/s asked (beyond even the 2.4 m/s at which nothing can be held upright): the reference
  // stops at the envelope. After 5 s the drive is killed: no setpoint, a controlled stop.
  const DriveRun r = run_drive("drive_clip_loss", domains::kDriveClipLoss, {"--speed", "3.0"}, "14", 5.0);
  ASSERT_TRUE(std::isfinite(r.drive_start_t));
  const json& d = r.controller["drive"];
  const double limit = d["speed_limit"].get<double>(), accel = d["max_accel"].get<double>();
  std::printf("speed limit %.4f m/s, accel %.2f m/s^2; clips %d, clipped periods %d, lost %d, max reference %.4f m/s\n",
              limit, accel, d["clips"].get<int>(), d["clipped_periods"].get<int>(), d["setpoints_lost"].get<int>(),
              d["max_reference_speed"].get<double>());
  EXPECT_GT(limit, 1.0);
  EXPECT_LT(limit, 2.4 * (1 - 10.0 / 28.13));  // below the speed where the narrow side is 10 deg
  EXPECT_GE(d["clips"].get<int>(), 1) << "the excessive setpoint was clipped";
  EXPECT_GT(d["clipped_periods"].get<int>(), 1000) << "for as long as it was asked";
  EXPECT_LE(d["max_reference_speed"].get<double>(), limit + 1e-9) << "never obeyed";
  EXPECT_EQ(d["setpoints_lost"].get<int>(), 1) << "the killed drive is one loss";
  EXPECT_FALSE(r.plant["safe_stop"].get<bool>()) << r.plant.dump(2);
  EXPECT_FALSE(r.plant["fell"].get<bool>());
  double v_max = 0;
  for (const auto& row : r.rows) v_max = std::max(v_max, speed_of(row));
  EXPECT_LT(v_max, limit * 1.1) << "the segway never went much faster than the envelope";
  // The stop: the last setpoint is older than the timeout 250 ms after the kill; from there the
  // reference slows at max_accel (limit/accel s), the segway some 0.3 s behind it.
  const double kill_t = r.drive_start_t + 5.0, stop_s = limit / accel;
  double v_at_kill = NAN, x_at_kill = NAN, v_1s = NAN, worst_decel = 0, t_stopped = NAN;
  for (std::size_t i = 0; i < r.rows.size(); ++i) {
    const auto& row = r.rows[i];
    if (row[0] < kill_t) continue;
    if (std::isnan(v_at_kill)) {
      v_at_kill = speed_of(row);
      x_at_kill = position_of(row);
    }
    if (std::isnan(v_1s) && row[0] >= kill_t + 1.25) v_1s = speed_of(row);
    if (std::isnan(t_stopped) && std::abs(speed_of(row)) < 0.02) t_stopped = row[0] - kill_t;
    if (i >= 100) worst_decel = std::max(worst_decel, (speed_of(r.rows[i - 100]) - speed_of(row)) / (row[0] - r.rows[i - 100][0]));
  }
  const double travelled = position_of(r.rows.back()) - x_at_kill;
  std::printf("at the kill %.3f m/s, 1 s after the timeout %.3f m/s, stopped (< 0.02 m/s) %.2f s after the kill; "
              "worst deceleration over 0.1 s %.3f m/s^2; %.3f m from the kill to the stop\n",
              v_at_kill, v_1s, t_stopped, worst_decel, travelled);
  EXPECT_GT(v_at_kill, 0.9 * limit);
  EXPECT_LT(worst_decel, 2.0 * accel) << "never braking much harder than max_accel";
  EXPECT_LT(std::abs(speed_of(r.rows.back())), 0.05) << "at rest at the end";
  if (kTimed) {  // times of the plant against the controller's clock: the release build's
    EXPECT_GT(v_1s, v_at_kill - 1.0 * accel - 0.25) << "a controlled stop, not a jump to 0";
    EXPECT_GT(t_stopped, stop_s) << "no faster than max_accel allows";
    EXPECT_LT(t_stopped, 0.25 + stop_s + 2.5) << "stopped within the timeout, the ramp and 2.5 s of settling";
    const double ramp = 0.25 * v_at_kill + limit * limit / (2 * accel);
    // The loop lags a deceleration by some 0.5 s (to slow down it must first lean back, so the
    // wheel first speeds up), and the position window lets that lag stand: up to a metre more.
    EXPECT_GT(travelled, ramp - 0.2) << "not shorter than the timeout's and the ramp's distance";
    EXPECT_LT(travelled, ramp + 1.0) << "nor much longer";
  }
}

TEST(Drive, APositionSetpointIsReachedAndHeld) {
  // --position 2: the reference cruises toward it within the envelope, slows and stops on it.
  const DriveRun r = run_drive("drive_position", domains::kDrivePosition, {"--position", "2.0", "--duration", "9"}, "12");
  ASSERT_TRUE(std::isfinite(r.drive_start_t));
  const json& d = r.controller["drive"];
  double v_max = 0, x_max = 0;
  for (const auto& row : r.rows) {
    v_max = std::max(v_max, speed_of(row));
    x_max = std::max(x_max, position_of(row));
  }
  const double end = position_of(r.rows.back());
  std::printf("position: end at %.4f m (asked 2.0), %.4f m/s; peak speed %.3f m/s, farthest %.3f m; lost %d, ended %d\n",
              end, speed_of(r.rows.back()), v_max, x_max, d["setpoints_lost"].get<int>(),
              d["setpoint_streams_ended"].get<int>());
  // The loop lags the reference's braking (to slow down it first leans back) and overshoots;
  // toward a position the reference keeps its full position memory, and brings it back.
  EXPECT_LT(x_max - 2.0, 0.4) << "overshoot";
  EXPECT_FALSE(r.plant["safe_stop"].get<bool>()) << r.plant.dump(2);
  EXPECT_FALSE(r.plant["fell"].get<bool>());
  EXPECT_NEAR(end, 2.0, 0.05) << "stopped on the position asked";
  EXPECT_LT(std::abs(speed_of(r.rows.back())), 0.02);
  EXPECT_LT(v_max, d["speed_limit"].get<double>() * 1.1);
  EXPECT_EQ(d["clips"].get<int>(), 0);
  EXPECT_EQ(d["setpoints_lost"].get<int>(), 0) << "it had arrived when the drive ended: an end, not a loss";
  EXPECT_EQ(d["setpoint_streams_ended"].get<int>(), 1);
}
