# segway_rt: lock-free, allocation-free primitives for the control path (header-only).
add_library(segway_rt INTERFACE)
add_library(segway::rt ALIAS segway_rt)
target_include_directories(segway_rt INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/..)
