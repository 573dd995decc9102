// The per-frame paths of segway_hardware allocate nothing: encode, decode, bridge update,
// board sense and actuate.
#include <gtest/gtest.h>

#include "alloc_counter.h"
#include "hardware/board_model.h"
#include "hardware/protocol.h"
#include "hardware/sensor_bridge.h"

namespace segway::hw {
namespace {

TEST(HwAllocation, PerFramePathsAllocateNothing) {
  BoardModel board({.imu_angle_noise_rad = 0.001, .imu_rate_noise_rad_s = 0.01, .pwm_steps = 100}, 3);
  SensorBridge bridge(BoardInfo{});
  FrameDecoder decoder;
  Vector6 x = (Vector6() << 0.3, 0.1, -0.1, 2.0, 0.5, -0.5).finished();
  std::uint8_t wire[kMaxFrame];
  std::size_t decoded = 0;
  test::AllocationCounter count;
  for (std::uint32_t k = 0; k < 200; ++k) {
    const SensorFrame f = board.sense(x, k * 1000u);
    const std::size_t n = encode(f, static_cast<std::uint16_t>(k), wire, sizeof wire);
    decoded += decoder.feed(wire, n, [&](const Packet& p) {
      x[kPhi0] += bridge.update(std::get<SensorFrame>(p.msg))[kOmega0] * 1e-9;
    });
    board.actuate(SensorBridge::voltage_to_board(1.234, 24, 24000), true);
  }
  EXPECT_EQ(count.count(), 0u);
  EXPECT_EQ(decoded, 200u);
}

}  // namespace
}  // namespace segway::hw
