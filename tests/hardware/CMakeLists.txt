# The motor-board protocol, the bridge, the board model and the emulator's board: pure (the
# emulator over its pseudo-terminal is in tests/pty).
find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(segway_hardware_tests test_protocol.cpp test_bridge.cpp test_sensed_loop.cpp test_sensor_study.cpp)
target_link_libraries(segway_hardware_tests PRIVATE segway::studies segway_warnings GTest::gtest_main)
target_include_directories(segway_hardware_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
gtest_discover_tests(segway_hardware_tests PROPERTIES LABELS unit-pure DISCOVERY_TIMEOUT 60)

# The board emulator's board (tools/segway_board_sim/board_emulator.h) without its pty, on the
# test's own clock.
add_executable(segway_board_emulator_tests test_board_emulator.cpp)
target_link_libraries(segway_board_emulator_tests PRIVATE segway_board_emulator segway_warnings GTest::gtest_main)
gtest_discover_tests(segway_board_emulator_tests PROPERTIES LABELS unit-pure DISCOVERY_TIMEOUT 60)

# Its own executable: the allocation counter interposes malloc for the whole program.
add_executable(segway_hardware_alloc_tests test_hw_allocation.cpp)
target_link_libraries(segway_hardware_alloc_tests PRIVATE segway_alloc_counter segway::hardware segway_warnings
                      GTest::gtest_main)
gtest_discover_tests(segway_hardware_alloc_tests PROPERTIES LABELS unit-pure DISCOVERY_TIMEOUT 60)
