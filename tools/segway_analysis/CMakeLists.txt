find_package(nlohmann_json REQUIRED)
add_executable(segway-analysis main.cpp)
target_link_libraries(segway-analysis PRIVATE segway::studies segway::config segway::service CLI11::CLI11 nlohmann_json::nlohmann_json yaml-cpp
                      segway_warnings)
target_compile_definitions(segway-analysis PRIVATE
  SEGWAY_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot_figures.py")
# transient --from reads recordings (MCAP of segway-bridge) when the DDS side is built.
if(TARGET segway_recording)
  target_link_libraries(segway-analysis PRIVATE segway_recording)
  target_compile_definitions(segway-analysis PRIVATE SEGWAY_HAVE_RECORDING=1)
endif()
