# The pure math, one target per layer, each depending only on the layers before it
# (tests/scripts/check_layers.py holds the includes to this order):
#   model -> analysis -> control -> sim -> studies,   model -> hardware -> studies
# Eigen and SUNDIALS only: no DDS, logging or file I/O inside.
function(segway_math_library name)
  add_library(${name} ${ARGN})
  string(REPLACE "segway_" "segway::" alias ${name})
  add_library(${alias} ALIAS ${name})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_features(${name} PUBLIC cxx_std_20)
  target_link_libraries(${name} PRIVATE segway_warnings)
endfunction()

# The machine: parameters, the equations of motion, steady motions, boxes of parameter errors.
segway_math_library(segway_model model/segway_params.cpp model/segway_model.cpp model/steady_motion.cpp
                    model/parameter_box.cpp)
target_link_libraries(segway_model PUBLIC Eigen3::Eigen)

# The linear analysis: linearisation, controllability, the null-controllable region, the
# supervisor's envelope.
segway_math_library(segway_analysis analysis/linearization.cpp analysis/frobenius.cpp analysis/controllability.cpp
                    analysis/null_controllable.cpp analysis/lyapunov.cpp analysis/envelope.cpp)
target_link_libraries(segway_analysis PUBLIC segway::model)

# The laws.
segway_math_library(segway_control control/pole_placement.cpp control/lqr.cpp control/maxdoa.cpp
                    control/law_factory.cpp control/control_law.cpp control/rider.cpp control/rider_envelope.cpp control/two_mode_law.cpp
                    control/drive.cpp control/excitation.cpp)
target_link_libraries(segway_control PUBLIC segway::analysis)

# The plant integrated by CVODE, and the sampled loop of a law on it.
segway_math_library(segway_sim sim/simulator.cpp)
target_link_libraries(segway_sim PUBLIC segway::control
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunlinsoldense_shared
          SUNDIALS::sunmatrixdense_shared)

# segway_hardware: the motor-board serial protocol (codec), the host's sensor bridge and a
# model of the board (the board emulator's and the tests'). No I/O, and no allocation per frame.
segway_math_library(segway_hardware hardware/protocol.cpp hardware/sensor_bridge.cpp hardware/board_model.cpp)
target_link_libraries(segway_hardware PUBLIC segway::model)

# The studies the analysis CLI only calls: basins and the nonlinear domain, the tuner, the
# spring and rider studies' plant study, robustness over a box, the loop through sensors.
segway_math_library(segway_studies studies/basin.cpp studies/domain_search.cpp studies/tune.cpp
                    studies/plant_study.cpp studies/robustness.cpp studies/sensed_loop.cpp studies/sensor_study.cpp)
target_link_libraries(segway_studies PUBLIC segway::sim segway::hardware PRIVATE Threads::Threads)

# Identification: the plant's parameters from a recorded run; Ceres for its output-error stage.
find_package(Ceres REQUIRED)
segway_math_library(segway_identify identify/identify.cpp)
target_link_libraries(segway_identify PUBLIC segway::model PRIVATE Ceres::ceres)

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
