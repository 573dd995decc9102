// Identification from a recorded run (common/identify, segway-analysis identify's readers):
// closed-loop runs of the CVODE plant, its parameters set away from the config's, excited by a
// chirp; read back from the state or through the board's sensors; and the runs identify must
// refuse.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "control/law_factory.h"
#include "hardware/board_model.h"
#include "hardware/sensor_bridge.h"
#include "identify/identify.h"
#include "refusal.h"
#include "states.h"
#include "run_file.h"
#include "sim/simulator.h"

using namespace segway;

namespace {

constexpr double kPeriod = 1e-3;

/// The excitation: a chirp from 0.2 to 6 Hz over the run (amplitude V), or a PRBS of 40 ms
/// steps (amplitude V, seeded).
struct Excitation {
  enum Kind { kChirp, kPrbs, kNone } kind = kChirp;
  double amplitude = 3.0;
  std::uint64_t seed = 1;
};

/// The plant the test identifies: every fitted parameter away from the config's (the prior).
SegwayParams truth() {
  return {.m2 = 50 * 1.25,  // a rider 12.5 kg heavier: two unstable modes
          .rho2 = 0.3 * 0.85, .r2 = 0.25 * 1.1, .c0 = 100 * 0.75, .b0 = 5 * 1.3, .motor = {.c_u = 2 * 0.8, .c_v = 4 * 1.2}};
}

/// A closed-loop run at 1 kHz: LQR designed for the true plant (what law holds it does not
/// matter to identification), the excitation added, the bound applied; each row the state
/// and the voltage held over the period that ends there, as segway-plant's telemetry has it.
/// With `sensors`, the states recorded are what the host's sensor bridge estimates from the
/// board's frames (and the law sees those).
identify::Run closed_loop_run(const SegwayParams& plant, double seconds, const Excitation& e,
                              const hw::BoardImperfections* sensors = nullptr, double phi1_deg = 3.0) {
  const SegwayModel model(plant);
  const auto law = make_control_law(model, {.law = "lqr"});
  Simulator sim(model, {.rtol = 1e-10, .atol = 1e-12});
  sim.reset(0, test::lean(phi1_deg * kRadPerDeg));
  std::unique_ptr<hw::BoardModel> board;
  std::unique_ptr<hw::SensorBridge> bridge;
  if (sensors) {
    board = std::make_unique<hw::BoardModel>(*sensors, 7);
    bridge = std::make_unique<hw::SensorBridge>(board->info(1000), hw::BridgeConfig{});
  }
  std::mt19937_64 rng(e.seed);
  double prbs = e.amplitude;
  identify::Run run;
  run.source = "simulated";
  double u_prev = 0;
  const long steps = std::lround(seconds / kPeriod);
  for (long k = 0; k <= steps; ++k) {
    const double t = k * kPeriod;
    Vector6 seen = sim.state();
    if (bridge) seen = bridge->update(board->sense(sim.state(), static_cast<std::uint32_t>(k * 1000)));
    run.t.push_back(t);
    run.x.push_back(seen);
    run.u.push_back(u_prev);
    run.delay_s.push_back(0);
    double ex = 0;
    if (e.kind == Excitation::kChirp) {
      const double f0 = 0.2, f1 = 6.0;
      ex = e.amplitude * std::sin(2 * M_PI * (f0 * t + (f1 - f0) * t * t / (2 * seconds)));
    } else if (e.kind == Excitation::kPrbs) {
      if (k % 40 == 0) prbs = (rng() & 1) ? e.amplitude : -e.amplitude;
      ex = prbs;
    }
    const double u = saturate(law->voltage(seen) + ex, plant.motor.u0);
    EXPECT_EQ(sim.step(u, kPeriod), StepStatus::kOk);
    u_prev = u;
  }
  return run;
}

/// The run without its samples [from, from + n).
identify::Run without(identify::Run r, std::ptrdiff_t from, std::ptrdiff_t n = 1) {
  r.t.erase(r.t.begin() + from, r.t.begin() + from + n);
  r.x.erase(r.x.begin() + from, r.x.begin() + from + n);
  r.u.erase(r.u.begin() + from, r.u.begin() + from + n);
  r.delay_s.erase(r.delay_s.begin() + from, r.delay_s.begin() + from + n);
  return r;
}

double rel(double identified, double truth) { return std::abs(identified - truth) / std::abs(truth); }

const identify::Parameter& param(const identify::Result& r, const std::string& name) {
  for (const auto& p : r.physical)
    if (p.name == name) return p;
  throw std::invalid_argument(name);
}

void expect_within(const identify::Result& r, const SegwayParams& t, double tol) {
  const std::pair<const char*, double> want[] = {
      {"m2", t.m2}, {"c0", t.c0}, {"b0", t.b0}, {"c_u", t.motor.c_u}, {"c_v", t.motor.c_v}};
  for (const auto& [name, value] : want) {
    const auto& p = param(r, name);
    std::printf("  %-4s truth %8.4f identified %8.4f ± %.2g (%.2f %%)\n", name, value, p.value, p.se,
                100 * rel(p.value, value));
    EXPECT_LE(rel(p.value, value), tol) << name;
    EXPECT_TRUE(p.identified) << name;
  }
}

}  // namespace

TEST(Identify, TheLinearStageIsExactOnNoiseFreeData) {
  // Stage 1 alone, unfiltered, on a clean 1 kHz run: the midpoint equations hold to O(h²),
  // so every parameter comes back to a fraction of a percent (a wrong regressor column
  // would not).
  const SegwayParams t = truth();
  const auto run = closed_loop_run(t, 10, {});
  const auto r = identify::identify(run, SegwayParams{}, {.cutoff_hz = 0, .refine = false});
  expect_within(r, t, 0.005);
  EXPECT_LT(rel(param(r, "r2").value, t.r2), 0.005);
  EXPECT_LT(rel(param(r, "rho2").value, t.rho2), 0.01);
  // A loop that overran: 20 states measured two periods late. Those intervals are left out
  // (when their voltage changed is not known) and said so; the rest fits as well.
  auto late = run;
  for (int i = 0; i < 20; ++i) late = without(late, 1000 + 400 * i);
  const auto rl = identify::identify(late, SegwayParams{}, {.cutoff_hz = 0, .refine = false});
  expect_within(rl, t, 0.005);
  ASSERT_FALSE(rl.notes.empty());
  EXPECT_NE(rl.notes.front().find("20 intervals where the loop overran"), std::string::npos) << rl.notes.front();
}

TEST(Identify, TwentySecondsOfChirpGiveTheParametersWithinThreePercent) {
  // The target of issue 16 on the simulated plant: every parameter 25-30 % away from the
  // config's, a 20 s excitation run; then the held-out run (another excitation) predicted by
  // the identified model's free closed-loop run within 1 degree of phi1 over 2 s.
  const SegwayParams t = truth();
  const auto run = closed_loop_run(t, 20, {});
  const auto r = identify::identify(run, SegwayParams{}, {});
  ASSERT_TRUE(r.refined) << r.solver_report;
  expect_within(r, t, 0.03);
  const auto held = closed_loop_run(t, 4, {.kind = Excitation::kPrbs, .amplitude = 2.0, .seed = 9}, nullptr, -2.0);
  const auto law = make_control_law(SegwayModel(t), {.law = "lqr"});
  const identify::Law closed = [&](const Vector6& x) { return law->voltage(x); };
  const double err = identify::prediction_error(r.params, held, 200, 2.0, closed) * kDegPerRad;
  const double prior_err = identify::prediction_error(SegwayParams{}, held, 200, 2.0, closed) * kDegPerRad;
  std::printf("held-out prediction over 2 s: max |dphi1| %.4f deg identified, %.4f deg the prior\n", err, prior_err);
  EXPECT_LT(err, 1.0);
  EXPECT_GT(prior_err, err);
}

TEST(Identify, ThroughTheBoardsSensorsTheParametersAreWithinTenPercent) {
  // The same run seen through the board: 8192 and 16384 counts per revolution, IMU noise of
  // 2 mrad and 10 mrad/s, the host's rate trackers. Stage 1 is biased by the noise in its
  // regressor; stage 2 is not.
  const SegwayParams t = truth();
  const hw::BoardImperfections sensors{.imu_angle_noise_rad = 0.002, .imu_rate_noise_rad_s = 0.01};
  const auto run = closed_loop_run(t, 20, {}, &sensors);
  const auto r = identify::identify(run, SegwayParams{}, {});
  ASSERT_TRUE(r.refined) << r.solver_report;
  expect_within(r, t, 0.10);
}

TEST(Identify, ARunWithoutExcitationIsRefused) {
  // A machine balancing at rest: no voltage to speak of.
  const auto run = closed_loop_run(SegwayParams{}, 10, {.kind = Excitation::kNone}, nullptr, 0.0);
  const std::string what = test::refusal([&] { identify::identify(run, SegwayParams{}, {}); });
  EXPECT_NE(what.find("no excitation"), std::string::npos) << what;
  EXPECT_NE(what.find("--excite"), std::string::npos) << what;
}

TEST(Identify, ATooShortRunIsRefused) {
  const auto run = closed_loop_run(SegwayParams{}, 2, {});
  const std::string what = test::refusal([&] { identify::identify(run, SegwayParams{}, {}); });
  EXPECT_NE(what.find("too short: 2 s"), std::string::npos) << what;
}

TEST(Identify, ANonFiniteValueOrAGapIsRefusedNamingWhere) {
  auto run = closed_loop_run(SegwayParams{}, 6, {});
  auto bad = run;
  bad.x[1234][kOmega2] = NAN;
  const std::string what = test::refusal([&] { identify::check(bad, {}); });
  EXPECT_NE(what.find("sample 1234 (t = 1.234 s): omega2 is not finite"), std::string::npos) << what;
  auto gap = without(run, 3000, 100);
  const std::string gapped = test::refusal([&] { identify::check(gap, {}); });
  EXPECT_NE(gapped.find("a gap in the samples at t = 2.999 s"), std::string::npos) << gapped;
  EXPECT_NE(gapped.find("101 periods later"), std::string::npos) << gapped;
  gap.complete = true;  // every state known present: the step is the loop's overrun, left out
  EXPECT_NO_THROW(identify::check(gap, {}));
}

TEST(Identify, TheTelemetryReaderNamesMissingColumnsAndBadFields) {
  const auto dir = std::filesystem::temp_directory_path() / ("segway_identify_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto csv = (dir / "telemetry.csv").string();
  std::ofstream(csv) << "t,phi0,phi1,omega0,omega1,omega2,rtt_us,flags\n0,0,0,0,0,0,0,0\n";
  std::string what = test::refusal([&] { identify::read_run(dir.string()); });
  EXPECT_NE(what.find("missing columns phi2, u"), std::string::npos) << what;
  std::ofstream(csv) << "t,phi0,phi1,phi2,omega0,omega1,omega2,u,rtt_us,flags\n0,0,0,0,0,0,0,0,nan,0\n0.001,0,0,0,0,x1,0,0,120.5,0\n";
  what = test::refusal([&] { identify::read_run(csv); });
  EXPECT_NE(what.find("telemetry.csv:3: column omega1 is not a number ('x1')"), std::string::npos) << what;
  std::ofstream(csv) << "t,phi0,phi1,phi2,omega0,omega1,omega2,u,rtt_us,flags\n0,0,0,0,0,0,0,0,nan,0\n0.001,0,0,0,0,1,0,2,120.5,0\n";
  auto run = identify::read_run(dir.string());
  EXPECT_FALSE(run.complete) << "no plant summary beside it: whether rows were lost is not known";
  std::ofstream(dir / "plant.json") << R"({"telemetry_rows_dropped": 0})";
  EXPECT_TRUE(identify::read_run(dir.string()).complete);
  std::ofstream(dir / "plant.json") << R"({"telemetry_rows_dropped": 3})";
  what = test::refusal([&] { identify::read_run(dir.string()); });
  EXPECT_NE(what.find("the plant's telemetry writer dropped 3 rows"), std::string::npos) << what;
  run = identify::read_telemetry(csv);
  ASSERT_EQ(run.t.size(), 2u);
  EXPECT_DOUBLE_EQ(run.u[1], 2.0);
  EXPECT_DOUBLE_EQ(run.delay_s[1], 120.5e-6);  // the round trip: when the new voltage took over
  EXPECT_DOUBLE_EQ(run.delay_s[0], 0.0);       // no command applied that period
  std::filesystem::remove_all(dir);
  what = test::refusal([&] { identify::read_run(dir.string()); });  // gone
  EXPECT_NE(what.find("no such file or directory"), std::string::npos) << what;
}

