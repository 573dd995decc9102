#pragma once
/// @file
/// Every DDS domain a test runs on, in one place. ctest runs cases in parallel, and two
/// participants of one domain find each other whatever test started them: each case that
/// starts a participant (or a loop of them) takes a domain here, and the static_assert below
/// refuses two that overlap. The bridge cases serve on port 18000 + their domain (the netns one
/// too), the discovery-server case on 11800 + its own.
///
/// Domains used outside C++ are reserved here too, so that a new case does not take them:
/// deploy/package.sh's loop (the package test) 229, the soaks in the suite 230 and 231 (serial)
/// (tests/integration/CMakeLists.txt), tests/scripts/test_reports.py 232 and its Cyclone
/// baseline 182 (bench_loop.py: domain − 50). Its dds_pingpong baseline takes 132 (domain − 100),
/// the netns discovery-server case's: that case's participants live in network namespaces of
/// their own, where no other case's traffic reaches.

#include <iterator>

namespace segway::test::domains {

// The real-time loop (test_loop.cpp).
inline constexpr int kLockstep = 71, kRealTime = 72, kDeadline = 73, kSafeStop = 74, kSafeStopReset = 75,
                     kRealTimeHousekeeping = 76;
// Faults and hot standby (test_faults.cpp).
inline constexpr int kStandbyKill = 81, kStandbyStop = 82, kRestartController = 83, kRestartPlant = 84,
                     kRestartSupervisor = 85, kFloodBaseline = 86, kFlood = 87, kBadStates = 88,
                     kHostileSecondWriter = 115, kReadersKilled = 123;
// The serial path (test_serial.cpp).
inline constexpr int kSerialBoardReplaced = 89, kSerialFig4 = 90, kSerialCorrupt = 91, kSerialBoardKilled = 92,
                     kSerialBridgeStalled = 93, kSerialVersion = 94, kSerialConfig = 95, kSerialRiderStep = 114,
                     kSerialIdentify = 119, kSerialHostStall = 122;
// The control path's threads (unit: test_control_path_dds.cpp).
inline constexpr int kAllocListener = 96, kLawThreadWaitSet = 97, kLawThreadListener = 98, kAllocRiderOnline = 99,
                     kAllocWaitSet = 116, kAllocPlantLoop = 117, kAllocDriving = 174, kAllocPlantCommand = 175;
// A plant that is not the model, the rider (test_mismatch.cpp): each first of five in a row.
inline constexpr int kMismatchFirst = 101, kRiderOnlineFirst = 106, kMismatchRuns = 5;
inline constexpr int kRiderStepOnline = 111, kRiderStepFixed = 112, kTwoModes80 = 113;
// Identification from an excited run (test_identify_loop.cpp).
inline constexpr int kIdentifyLoop = 118, kRiderOutOfRange = 120, kRiderBeyondHold = 121;
// Hosts in network namespaces (test_netns.cpp).
inline constexpr int kNetnsLoop = 130, kNetnsLinkDown = 131, kNetnsDiscoveryServer = 132, kNetnsSecure = 133,
                     kNetnsBridge = 134;
inline constexpr int kDiscoveryServer = 141, kConfigDigest = 142;
// DDS Security (test_security.cpp).
inline constexpr int kSecurityLoop = 160, kSecurityOutsider = 161, kSecurityObserver = 162, kSecurityPermissions = 163,
                     kSecurityOtherCa = 164, kSecurityIdentity = 165, kSecurityGrants = 166, kSecurityBridge = 168;
// Driving (test_drive.cpp).
inline constexpr int kDriveCruise = 171, kDriveClipLoss = 172, kDrivePosition = 173;
// The bridge, replay, ROS 2 names (test_bridge.cpp, test_ros2.cpp).
inline constexpr int kBridgeClients = 206, kRos2 = 207, kBridgeBrowser = 208, kBridgeHostile = 209, kReplay = 210;
// Bad input (test_bad_input.cpp).
inline constexpr int kBadCommands = 61, kStaleCommands = 62, kNoPlantPeer = 226, kNoDataPeers = 227, kBadDrive = 228;
// Reserved: used outside C++ (see above).
inline constexpr int kReservedPackage = 229, kReservedSoak = 230, kReservedSoakSerial = 231,
                     kReservedReports = 232, kReservedReportsCyclone = 182;

struct Range {
  int first, count = 1;
};
inline constexpr Range kAll[] = {
    {kLockstep}, {kRealTime}, {kDeadline}, {kSafeStop}, {kSafeStopReset}, {kRealTimeHousekeeping}, {kStandbyKill},
    {kStandbyStop}, {kRestartController}, {kRestartPlant}, {kRestartSupervisor}, {kReadersKilled}, {kFloodBaseline},
    {kFlood}, {kBadStates}, {kHostileSecondWriter}, {kSerialBoardReplaced}, {kSerialFig4}, {kSerialCorrupt},
    {kSerialBoardKilled}, {kSerialBridgeStalled}, {kSerialVersion}, {kSerialConfig}, {kSerialRiderStep},
    {kSerialIdentify}, {kSerialHostStall}, {kAllocListener}, {kLawThreadWaitSet}, {kLawThreadListener},
    {kAllocRiderOnline}, {kAllocWaitSet}, {kAllocPlantLoop}, {kAllocDriving}, {kAllocPlantCommand},
    {kMismatchFirst, kMismatchRuns}, {kRiderOnlineFirst, kMismatchRuns}, {kRiderStepOnline}, {kRiderStepFixed},
    {kTwoModes80}, {kIdentifyLoop}, {kRiderOutOfRange}, {kRiderBeyondHold}, {kNetnsLoop}, {kNetnsLinkDown},
    {kNetnsDiscoveryServer}, {kNetnsSecure}, {kNetnsBridge}, {kDiscoveryServer}, {kConfigDigest}, {kSecurityLoop},
    {kSecurityOutsider}, {kSecurityObserver}, {kSecurityPermissions}, {kSecurityOtherCa}, {kSecurityIdentity},
    {kSecurityGrants}, {kSecurityBridge}, {kDriveCruise}, {kDriveClipLoss}, {kDrivePosition}, {kBridgeClients},
    {kRos2}, {kBridgeBrowser}, {kBridgeHostile}, {kReplay}, {kBadCommands}, {kStaleCommands}, {kNoPlantPeer},
    {kNoDataPeers}, {kBadDrive}, {kReservedPackage}, {kReservedSoak}, {kReservedSoakSerial}, {kReservedReports},
    {kReservedReportsCyclone}};

/// No two ranges overlap, and every domain is one Fast DDS can take (0-232 with the default
/// port mapping).
consteval bool all_distinct() {
  for (std::size_t i = 0; i < std::size(kAll); ++i) {
    if (kAll[i].first < 0 || kAll[i].first + kAll[i].count - 1 > 232) return false;
    for (std::size_t j = i + 1; j < std::size(kAll); ++j)
      if (kAll[i].first < kAll[j].first + kAll[j].count && kAll[j].first < kAll[i].first + kAll[i].count) return false;
  }
  return true;
}
static_assert(all_distinct(), "two test cases share a DDS domain: give one of them a free domain in domains.h");

}  // namespace segway::test::domains

/// The cases say domains::kX wherever their namespace is.
namespace domains = segway::test::domains;
