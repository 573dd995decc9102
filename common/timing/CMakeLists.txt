# segway_timing: periodic execution on CLOCK_MONOTONIC (header-only).
add_library(segway_timing INTERFACE)
add_library(segway::timing ALIAS segway_timing)
target_include_directories(segway_timing INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/..)
