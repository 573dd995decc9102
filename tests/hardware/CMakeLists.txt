# The motor-board protocol, the bridge, the board model and the emulator's board (unit), and the emulator executable
# driven over its pseudo-terminal (integration).
find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(segway_hardware_tests test_protocol.cpp test_bridge.cpp test_sensed_loop.cpp test_sensor_study.cpp)
target_link_libraries(segway_hardware_tests PRIVATE segway::studies segway_warnings GTest::gtest_main)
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

# The emulator over its pty: real time, so serial (like the loop tests), label integration.
find_package(nlohmann_json REQUIRED)
set(SEGWAY_HW_TEST_OUT ${CMAKE_BINARY_DIR}/test-output)
file(MAKE_DIRECTORY ${SEGWAY_HW_TEST_OUT})
add_executable(segway_board_sim_tests test_board_sim.cpp)
target_link_libraries(segway_board_sim_tests PRIVATE segway::hardware segway_warnings nlohmann_json::nlohmann_json
                      GTest::gtest_main)
target_include_directories(segway_board_sim_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/integration
                           ${PROJECT_SOURCE_DIR}/tests/support)
target_compile_definitions(segway_board_sim_tests PRIVATE
  SEGWAY_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SEGWAY_TEST_OUT="${SEGWAY_HW_TEST_OUT}"
  SEGWAY_BOARD_SIM_BIN="$<TARGET_FILE:segway-board-sim>")
add_dependencies(segway_board_sim_tests segway-board-sim)
gtest_discover_tests(segway_board_sim_tests PROPERTIES LABELS integration-pty TIMEOUT 60 RUN_SERIAL TRUE
                     DISCOVERY_TIMEOUT 60)
