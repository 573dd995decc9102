# segway_loop: the loop's pure stages (the state stream's checks), header-only: no DDS, no
# allocation, no lock. plant_state.h adapts a PlantState sample (needs segway::idl).
add_library(segway_loop INTERFACE)
add_library(segway::loop ALIAS segway_loop)
target_include_directories(segway_loop INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(segway_loop INTERFACE cxx_std_20)
