// The identification run's excitation (control/excitation.h): what it adds, when it holds
// off, that it is deterministic and allocation-free, and what it refuses.
#include <gtest/gtest.h>

#include <cmath>

#include "alloc_counter.h"
#include "analysis/controllability.h"
#include "control/excitation.h"
#include "refusal.h"
#include "states.h"

using namespace segway;

namespace {
const SegwayModel model{SegwayParams{}};

ExcitationSpec chirp(double amplitude = 3) { return {.kind = ExcitationSpec::Kind::kChirp, .amplitude = amplitude}; }
}  // namespace

TEST(Excitation, AChirpSweepsFromF0ToF1WithinItsAmplitudeFromTheFirstState) {
  Excitation e(chirp(), 24, std::nullopt);
  const Vector6 x = Vector6::Zero();
  EXPECT_DOUBLE_EQ(e.voltage(7.0, x), 0.0);  // the first state's time is its t = 0: sin(0)
  double peak = 0;
  int crossings = 0;
  double prev = 0;
  for (int k = 1; k <= 20000; ++k) {  // one sweep, 20 s at 1 kHz
    const double v = e.voltage(7.0 + k * 1e-3, x);
    peak = std::max(peak, std::abs(v));
    if (prev < 0 && v >= 0) ++crossings;
    prev = v;
  }
  EXPECT_NEAR(peak, 3.0, 1e-3);
  // The phase f0 t + (f1 - f0) t²/(2T) reaches 0.2·20 + 5.8·10 = 62 cycles over the sweep.
  EXPECT_NEAR(crossings, 62, 1);
  EXPECT_EQ(e.excited(), 20001u);
}

TEST(Excitation, APrbsIsTwoLevelsHeldAndTheSameForTheSameSeed) {
  ExcitationSpec s{.kind = ExcitationSpec::Kind::kPrbs, .amplitude = 2};
  Excitation a(s, 24, std::nullopt), b(s, 24, std::nullopt);
  s.seed = 2;
  Excitation c(s, 24, std::nullopt);
  int changes = 0, differ = 0;
  double prev = 0;
  for (int k = 0; k < 4000; ++k) {
    const double t = k * 1e-3, va = a.voltage(t, Vector6::Zero());
    EXPECT_EQ(std::abs(va), 2.0);
    EXPECT_EQ(va, b.voltage(t, Vector6::Zero()));
    if (va != c.voltage(t, Vector6::Zero())) ++differ;
    if (k % 40 != 0) EXPECT_EQ(va, prev) << "a level changed inside its 40 ms hold at k = " << k;
    if (k > 0 && va != prev) ++changes;
    prev = va;
  }
  EXPECT_GT(changes, 25);  // ~50 of 100 holds change level
  EXPECT_GT(differ, 1000);
}

TEST(Excitation, ItHoldsOffBeyondTheMarginAndAfterItsDuration) {
  const auto region = analyze_controllability(model).region;
  ASSERT_TRUE(region);
  Excitation e({.kind = ExcitationSpec::Kind::kChirp, .amplitude = 3, .duration_s = 1.0}, 24, region);  // chirp(), 1 s
  const Vector6 far = test::lean(0.6 * region->limit_angle);    // margin 0.6 ≥ 0.5
  const Vector6 near = test::lean(0.45 * region->limit_angle);  // under 0.5, above 0.8 · 0.5
  e.voltage(0, Vector6::Zero());
  EXPECT_NE(e.voltage(0.01, near), 0.0);
  EXPECT_EQ(e.voltage(0.02, far), 0.0);
  EXPECT_EQ(e.voltage(0.03, near), 0.0) << "back on before the margin fell below 0.8 of its bound";
  const Vector6 home = test::lean(0.1 * region->limit_angle);
  EXPECT_NE(e.voltage(0.04, home), 0.0);
  EXPECT_EQ(e.held_off(), 2u);
  EXPECT_NEAR(e.max_margin(), 0.6, 1e-9);
  EXPECT_EQ(e.voltage(1.5, home), 0.0) << "past its duration";
}

TEST(Excitation, ItAllocatesNothing) {
  Excitation e(chirp(), 24, analyze_controllability(model).region);
  Excitation p({.kind = ExcitationSpec::Kind::kPrbs, .amplitude = 3}, 24, std::nullopt);  // chirp()'s amplitude
  e.voltage(0, Vector6::Zero());
  test::AllocationCounter count;
  double sum = 0;
  for (int k = 0; k < 1000; ++k) sum += e.voltage(k * 1e-3, Vector6::Constant(1e-3)) + p.voltage(k * 1e-3, Vector6::Zero());
  EXPECT_EQ(count.count(), 0u);
  EXPECT_TRUE(std::isfinite(sum));
}

TEST(Excitation, BadSpecsAreRefusedNamingWhat) {
  auto refused = [](ExcitationSpec s, const char* says) {
    const std::string what = test::refusal([&] { Excitation e(s, 24, std::nullopt); });
    EXPECT_NE(what.find(says), std::string::npos) << what;
  };
  refused(chirp(0), "the amplitude must be in (0, u0");
  refused(chirp(30), "the amplitude must be in (0, u0");
  constexpr auto kChirp = ExcitationSpec::Kind::kChirp;  // chirp() but for one field
  refused({.kind = kChirp, .amplitude = 3, .f1 = 0.1}, "0 < f0 < f1");
  refused({.kind = kChirp, .amplitude = 3, .margin = 1.5}, "the margin must be in (0, 1]");
  refused({.kind = kChirp, .amplitude = 3, .duration_s = -1}, "the duration must be >= 0");
  EXPECT_THROW(parse_excitation_kind("sine"), std::invalid_argument);
  EXPECT_EQ(parse_excitation_kind("prbs"), ExcitationSpec::Kind::kPrbs);
}
