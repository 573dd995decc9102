# The motor-board protocol, the bridge, the board model (unit) and the emulator executable
# driven over its pseudo-terminal (integration).
find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(segway_hardware_tests test_protocol.cpp test_bridge.cpp)
target_link_libraries(segway_hardware_tests PRIVATE segway::hardware segway_warnings GTest::gtest_main)
gtest_discover_tests(segway_hardware_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
