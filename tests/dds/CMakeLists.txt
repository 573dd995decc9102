# Fast DDS inside the test process (label unit-dds): the control path's threads with the real
# nodes, their scheduling and their allocations (the same allocation counter as tests/unit).
find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(segway_control_path_tests test_control_path.cpp)
target_link_libraries(segway_control_path_tests PRIVATE segway_alloc_counter segway_controller_node
                      segway_supervisor_node segway_plant_node util GTest::gtest_main)
target_compile_definitions(segway_control_path_tests PRIVATE SEGWAY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(segway_control_path_tests PROPERTIES LABELS unit-dds DISCOVERY_TIMEOUT 60)
