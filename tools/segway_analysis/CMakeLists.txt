find_package(nlohmann_json REQUIRED)
# A recorded run read for identification (telemetry.csv, or an MCAP recording where built).
add_library(segway_run_file run_file.cpp)
target_include_directories(segway_run_file PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(segway_run_file PUBLIC segway::identify PRIVATE nlohmann_json::nlohmann_json segway_warnings)
if(TARGET segway_recording)
  target_link_libraries(segway_run_file PRIVATE segway_recording)
  target_compile_definitions(segway_run_file PRIVATE SEGWAY_HAVE_RECORDING=1)
endif()

add_executable(segway-analysis main.cpp identify_cmd.cpp)
target_link_libraries(segway-analysis PRIVATE segway_run_file segway::studies segway::config segway::service CLI11::CLI11 nlohmann_json::nlohmann_json yaml-cpp
                      segway_warnings)
target_compile_definitions(segway-analysis PRIVATE
  SEGWAY_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot_figures.py")
# transient --from reads recordings (MCAP of segway-bridge) when the DDS side is built.
if(TARGET segway_recording)
  target_link_libraries(segway-analysis PRIVATE segway_recording)
  target_compile_definitions(segway-analysis PRIVATE SEGWAY_HAVE_RECORDING=1)
endif()
