# segway_core: the pure math (model, analysis, control, simulation). Eigen and SUNDIALS
# only: no DDS, logging or file I/O inside.
add_library(segway_core
  model/segway_params.cpp
  model/segway_model.cpp
  model/steady_motion.cpp
  analysis/linearization.cpp
  analysis/frobenius.cpp
  analysis/controllability.cpp
  analysis/null_controllable.cpp
  analysis/lyapunov.cpp
  analysis/basin.cpp
  analysis/envelope.cpp
  analysis/robustness.cpp
  control/pole_placement.cpp
  control/lqr.cpp
  control/maxdoa.cpp
  control/law_factory.cpp
  control/control_law.cpp
  control/rider.cpp
  control/two_mode_law.cpp
  control/drive.cpp
  sim/simulator.cpp)
add_library(segway::core ALIAS segway_core)
target_include_directories(segway_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(segway_core PUBLIC cxx_std_20)
target_link_libraries(segway_core
  PUBLIC Eigen3::Eigen
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunlinsoldense_shared
          SUNDIALS::sunmatrixdense_shared Threads::Threads segway_warnings)

# segway_hardware: the motor-board serial protocol (codec), the host's sensor bridge and a
# model of the board. Pure like segway_core: no I/O, and no allocation per frame.
add_library(segway_hardware
  hardware/protocol.cpp
  hardware/sensor_bridge.cpp
  hardware/board_model.cpp
  hardware/sensed_loop.cpp
  hardware/sensor_study.cpp)
add_library(segway::hardware ALIAS segway_hardware)
target_include_directories(segway_hardware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(segway_hardware PUBLIC segway::core PRIVATE segway_warnings)

add_subdirectory(config)
add_subdirectory(logging)
add_subdirectory(timing)
add_subdirectory(rt)
add_subdirectory(loop)
add_subdirectory(service)
add_subdirectory(mcap)
add_subdirectory(observe)
if(SEGWAY_BUILD_DDS)
  add_subdirectory(dds)
endif()
