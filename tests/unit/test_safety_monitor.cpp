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
}  // namespace

TEST(SafetyMonitor, WaitsThenRuns) {
  SafetyMonitor m(cfg(), kMs);
  EXPECT_EQ(m.update({.now_ns = 10 * kMs}), Mode::kDegraded);
  EXPECT_EQ(m.reason(), "waiting for the plant");
  EXPECT_EQ(m.update(healthy(20 * kMs)), Mode::kRun);
}

TEST(SafetyMonitor, DegradedNearTheEdgeAndOnDeadlineMisses) {
  SafetyMonitor m(cfg(), kMs);
  auto o = healthy(100 * kMs);
  o.margin = 0.85;
  EXPECT_EQ(m.update(o), Mode::kDegraded);
  o = healthy(110 * kMs);
  EXPECT_EQ(m.update(o), Mode::kRun);
  o = healthy(120 * kMs);
  o.deadline_misses = 1;
  EXPECT_EQ(m.update(o), Mode::kDegraded);
  EXPECT_EQ(m.reason(), "deadline missed");
  o = healthy(200 * kMs);
  o.deadline_misses = 1;
  EXPECT_EQ(m.update(o), Mode::kDegraded) << "held for 100 ms";
  o = healthy(230 * kMs);
  o.deadline_misses = 1;
  EXPECT_EQ(m.update(o), Mode::kRun);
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
  auto o = healthy(10 * kMs);
  o.margin = 1.02;
  EXPECT_EQ(m.update(o), Mode::kSafeStop);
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
  o = healthy(600 * kMs);  // held for a second after the last one
  o.excess_answers = 1;
  EXPECT_EQ(m.update(o), Mode::kDegraded);
  o.now_ns = 1200 * kMs;
  o.last_state_ns = o.last_command_ns = o.now_ns - kMs / 2;
  EXPECT_EQ(m.update(o), Mode::kRun);
}

TEST(SafetyMonitor, DegradedWhileTheRiderEstimateIsUnconvergedOrOutOfItsRange) {
  SafetyMonitor m(cfg(), kMs);
  auto o = healthy(100 * kMs);
  o.rider_status = 1;  // RIDER_CONVERGING
  o.rider_kg = 52.4;
  EXPECT_EQ(m.update(o), Mode::kDegraded);
  EXPECT_EQ(m.reason(), "the rider estimate has not converged (52.4 kg)");
  o = healthy(110 * kMs);
  o.rider_status = 2;  // RIDER_CONVERGED
  o.rider_kg = 80;
  EXPECT_EQ(m.update(o), Mode::kRun);
  o = healthy(120 * kMs);
  o.rider_status = 3;  // RIDER_OUT_OF_RANGE
  o.rider_kg = 125;
  EXPECT_EQ(m.update(o), Mode::kDegraded);
  EXPECT_EQ(m.reason(), "the rider is outside the range the laws were designed for (the law's 125.0 kg)");
  o = healthy(130 * kMs);  // RIDER_OFF: a fixed law, the configured rider
  EXPECT_EQ(m.update(o), Mode::kRun);
  // Never SAFE_STOP for it: the law answering for the nearest rider it knows still holds.
  o = healthy(140 * kMs);
  o.rider_status = 3;
  EXPECT_NE(m.update(o), Mode::kSafeStop);
}
