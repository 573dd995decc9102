find_package(GTest REQUIRED)
include(GoogleTest)

add_library(segway_alloc_counter STATIC ${PROJECT_SOURCE_DIR}/tests/support/alloc_counter.cpp)
target_include_directories(segway_alloc_counter PUBLIC ${PROJECT_SOURCE_DIR}/tests/support)

add_executable(segway_unit_tests test_model.cpp test_analysis.cpp test_control.cpp test_config.cpp test_allocation.cpp)
target_link_libraries(segway_unit_tests PRIVATE segway_alloc_counter segway::core segway::config GTest::gtest_main)
target_compile_definitions(segway_unit_tests PRIVATE SEGWAY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(segway_unit_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
