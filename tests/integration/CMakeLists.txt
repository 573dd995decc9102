find_package(GTest REQUIRED)
find_package(nlohmann_json REQUIRED)
include(GoogleTest)

set(SEGWAY_TEST_OUT ${CMAKE_BINARY_DIR}/test-output)
file(MAKE_DIRECTORY ${SEGWAY_TEST_OUT})

add_executable(segway_integration_tests test_bad_input.cpp test_loop.cpp)
target_link_libraries(segway_integration_tests PRIVATE segway::core segway::config segway::dds segway::idl
                      nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(segway_integration_tests PRIVATE
  SEGWAY_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SEGWAY_TEST_OUT="${SEGWAY_TEST_OUT}"
  SEGWAY_PLANT_BIN="$<TARGET_FILE:segway-plant>"
  SEGWAY_CONTROLLER_BIN="$<TARGET_FILE:segway-controller>"
  SEGWAY_SUPERVISOR_BIN="$<TARGET_FILE:segway-supervisor>")
add_dependencies(segway_integration_tests segway-plant segway-controller segway-supervisor)
# Each case runs the real processes on its own domain. The real-time cases share the two
# cores with nothing else (RESOURCE_LOCK), so that their timing says something.
gtest_discover_tests(segway_integration_tests
  TEST_FILTER "BadConfig.*:BadCommands.*"
  PROPERTIES LABELS integration TIMEOUT 120 DISCOVERY_TIMEOUT 60)
gtest_discover_tests(segway_integration_tests
  TEST_FILTER "Lockstep.*:RealTime.*:Deadline.*:Supervisor.*"
  PROPERTIES LABELS "integration;rt" TIMEOUT 180 RUN_SERIAL TRUE DISCOVERY_TIMEOUT 60)
