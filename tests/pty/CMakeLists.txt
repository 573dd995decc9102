# A pseudo-terminal: the serial backend against a board on a pty (unit-pty), and the board
# emulator's executable driven over its pty in real time, so serial (integration-pty).
find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(segway_serial_backend_tests test_serial_backend.cpp)
target_link_libraries(segway_serial_backend_tests PRIVATE segway_alloc_counter segway_plant_node util GTest::gtest_main)
target_compile_definitions(segway_serial_backend_tests PRIVATE SEGWAY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(segway_serial_backend_tests PROPERTIES LABELS unit-pty DISCOVERY_TIMEOUT 60)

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
