// The supervisor's decision logic, apart from DDS.
#include <gtest/gtest.h>

#include <cmath>

#include "safety_monitor.h"

using namespace segway::supervisor;

namespace {
constexpr std::int64_t kMs = 1000000;
segway::config::SupervisorConfig cfg() { return {}; }  // 0.8 / 1.0 / 500 ms / 10 ms

Observation healthy(std::int64_t now) {
  return {.now_ns = now, .any_state = true, .last_state_ns = now - kMs / 2, .margin = 0.3, .abs_phi_max = 0.1,
          .any_command = true, .last_command_ns = now - kMs / 2, .first_state_ns = 0};
}
/// healthy(now), as `change` leaves it.
template <class F>
Observation healthy(std::int64_t now, F change) {
  Observation o = healthy(now);
  change(o);
  return o;
}
}  // namespace

TEST(SafetyMonitor, WaitsThenRuns) {
  SafetyMonitor m(cfg(), kMs);
  EXPECT_EQ(m.update({.now_ns = 10 * kMs}), Mode::kDegraded);
  EXPECT_EQ(m.reason(), "waiting for the plant");
  EXPECT_EQ(m.update(healthy(20 * kMs)), Mode::kRun);
}

TEST(SafetyMonitor, DegradedNearTheEdgeAndOnDeadlineMisses) {
  SafetyMonitor m(cfg(), kMs);
  EXPECT_EQ(m.update(healthy(100 * kMs, [](Observation& o) { o.margin = 0.85; })), Mode::kDegraded);
  EXPECT_EQ(m.update(healthy(110 * kMs)), Mode::kRun);
  const auto missed = [](Observation& o) { o.deadline_misses = 1; };
  EXPECT_EQ(m.update(healthy(120 * kMs, missed)), Mode::kDegraded);
  EXPECT_EQ(m.reason(), "deadline missed");
  EXPECT_EQ(m.update(healthy(200 * kMs, missed)), Mode::kDegraded) << "held for 100 ms";
  EXPECT_EQ(m.update(healthy(230 * kMs, missed)), Mode::kRun);
}

TEST(SafetyMonitor, LateCommandIsDegradedAndLostCommandIsSafeStop) {
  SafetyMonitor m(cfg(), kMs);
  auto o = healthy(1000 * kMs);
  o.last_command_ns = o.now_ns - 50 * kMs;
  EXPECT_EQ(m.update(o), Mode::kDegraded);
  EXPECT_EQ(m.reason(), "command late");
  o.last_command_ns = o.now_ns - 501 * kMs;
  EXPECT_EQ(m.update(o), Mode::kSafeStop);
}

TEST(SafetyMonitor, OutsideTheStripLatchesUntilReset) {
  SafetyMonitor m(cfg(), kMs);
  EXPECT_EQ(m.update(healthy(10 * kMs, [](Observation& o) { o.margin = 1.02; })), Mode::kSafeStop);
  EXPECT_NE(m.reason().find("controllability strip"), std::string::npos);
  EXPECT_EQ(m.update(healthy(20 * kMs)), Mode::kSafeStop) << "latched";
  EXPECT_EQ(m.reset_count(), 0u);
  m.reset();
  EXPECT_EQ(m.reset_count(), 1u);
  EXPECT_EQ(m.update(healthy(30 * kMs)), Mode::kRun);
}

TEST(SafetyMonitor, BeyondTheEstimatedRidersRegionTheReasonNamesThatRider) {
  SafetyMonitor m(cfg(), kMs);
  auto o = healthy(10 * kMs);
  o.margin = 1.3;
  o.margin_rider_kg = 120;
  EXPECT_EQ(m.update(o), Mode::kSafeStop);
  EXPECT_EQ(m.reason(), "outside the controllability strip and not recoverable (margin 1.300 of the estimated 120 kg "
                        "rider's region)");
}

TEST(SafetyMonitor, FallenIsSafeStopAndNoStripMeansNoMarginCheck) {
  SafetyMonitor m(cfg(), kMs);
  auto o = healthy(10 * kMs);
  o.margin = NAN;  // two unstable modes: no strip
  EXPECT_EQ(m.update(o), Mode::kRun);
  o.abs_phi_max = 1.7;
  EXPECT_EQ(m.update(o), Mode::kSafeStop);
  EXPECT_NE(m.reason().find("fallen"), std::string::npos);
}

TEST(SafetyMonitor, APlantBackendFaultIsSafeStopAndLatches) {
  SafetyMonitor m(cfg(), kMs);
  auto o = healthy(100 * kMs);
  EXPECT_EQ(m.update(o), Mode::kRun);
  o.plant_backend_fault = true;
  EXPECT_EQ(m.update(o), Mode::kSafeStop);
  EXPECT_NE(m.reason().find("plant backend fault"), std::string::npos) << m.reason();
  o = healthy(200 * kMs);  // healthy again: still latched
  EXPECT_EQ(m.update(o), Mode::kSafeStop);
  m.reset();
  EXPECT_EQ(m.update(o), Mode::kRun);
}

TEST(SafetyMonitor, ADifferentModelDigestIsDegradedNamingTheServiceWhileItLasts) {
  SafetyMonitor m(cfg(), kMs);
  auto o = healthy(100 * kMs);
  EXPECT_EQ(m.update(o), Mode::kRun);
  o.controller_digest_differs = 2;
  EXPECT_EQ(m.update(o), Mode::kDegraded);
  EXPECT_EQ(m.reason(), "config digest differs: controller 2");
  o.plant_digest_differs = true;
  EXPECT_EQ(m.update(o), Mode::kDegraded);
  EXPECT_EQ(m.reason(), "config digest differs: plant") << "the plant first";
  o.plant_digest_differs = false;
  o.controller_digest_differs = 0;
  EXPECT_EQ(m.update(o), Mode::kRun) << "RUN again once every digest agrees";
  EXPECT_LT(std::string("config digest differs: controller 4294967295").size(), 64u) << "fits SafetyStatus.reason";
}

TEST(SafetyMonitor, AStateAnsweredMoreOftenThanControllersConfiguredIsDegraded) {
  SafetyMonitor m(cfg(), kMs);
  auto o = healthy(100 * kMs);
  EXPECT_EQ(m.update(o), Mode::kRun);
  o.excess_answers = 1;
  o.excess_state_seq = 42;
  o.excess_count = 2;
  EXPECT_EQ(m.update(o), Mode::kDegraded);
  EXPECT_NE(m.reason().find("state 42 answered 2 times, 1 controllers configured"), std::string::npos) << m.reason();
  o = healthy(600 * kMs, [](Observation& x) { x.excess_answers = 1; });  // held for a second after the last one
  EXPECT_EQ(m.update(o), Mode::kDegraded);
  o.now_ns = 1200 * kMs;
  o.last_state_ns = o.last_command_ns = o.now_ns - kMs / 2;
  EXPECT_EQ(m.update(o), Mode::kRun);
}

TEST(SafetyMonitor, DegradedWhileTheRiderEstimateIsUnconvergedOrOutOfItsRange) {
  SafetyMonitor m(cfg(), kMs);
  // The estimate of the controller in command: RIDER_CONVERGING (1), RIDER_CONVERGED (2), RIDER_OUT_OF_RANGE (3).
  const auto rider = [](std::int64_t now, std::uint8_t status, double kg) {
    Observation o = healthy(now);
    o.rider_status = status;
    o.rider_kg = kg;
    return o;
  };
  EXPECT_EQ(m.update(rider(100 * kMs, 1, 52.4)), Mode::kDegraded);
  EXPECT_EQ(m.reason(), "the rider estimate has not converged (52.4 kg)");
  EXPECT_EQ(m.update(rider(110 * kMs, 2, 80)), Mode::kRun);
  EXPECT_EQ(m.update(rider(120 * kMs, 3, 125)), Mode::kDegraded);
  EXPECT_EQ(m.reason(), "the rider is outside the range the laws were designed for (the law's 125.0 kg)");
  EXPECT_EQ(m.update(healthy(130 * kMs)), Mode::kRun);  // RIDER_OFF: a fixed law, the configured rider
  // Never SAFE_STOP for it: the law answering for the nearest rider it knows still holds.
  EXPECT_NE(m.update(rider(140 * kMs, 3, 0)), Mode::kSafeStop);
}
