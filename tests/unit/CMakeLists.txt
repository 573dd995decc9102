find_package(GTest REQUIRED)
find_package(nlohmann_json REQUIRED)
include(GoogleTest)

add_library(segway_alloc_counter STATIC ${PROJECT_SOURCE_DIR}/tests/support/alloc_counter.cpp)
target_include_directories(segway_alloc_counter PUBLIC ${PROJECT_SOURCE_DIR}/tests/support)

add_executable(segway_unit_tests test_model.cpp test_analysis.cpp test_control.cpp test_config.cpp test_config_fuzz.cpp test_allocation.cpp test_maxdoa.cpp test_null_controllable.cpp
                                 test_integrators.cpp
                                 test_rt.cpp test_rider.cpp test_drive.cpp test_robustness.cpp test_state_stream.cpp
                                 test_mcap.cpp test_observe.cpp test_excitation.cpp)
target_link_libraries(segway_unit_tests PRIVATE segway_alloc_counter segway::studies segway::config segway::rt segway::loop
                      segway::mcap segway::observe nlohmann_json::nlohmann_json
                      yaml-cpp GTest::gtest_main)
target_compile_definitions(segway_unit_tests PRIVATE SEGWAY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(segway_unit_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/fuzz)
# Folders and labels say what a test needs (README.md, "Tests"): here unit-pure (the CPU only);
# tests/dds unit-dds (Fast DDS inside the test process), tests/pty unit-pty and integration-pty
# (a pseudo-terminal), tests/integration the real executables; unit-pure-slow the pure studies
# that take tens of seconds. `ctest -L pure -LE slow` runs in seconds anywhere; `-L unit` is all.
# (One label each: gtest_discover_tests cannot pass a list of labels through in CMake 3.25.)
gtest_discover_tests(segway_unit_tests TEST_FILTER "-Robustness.*:Envelope.*:RiderStudy.*"
                     PROPERTIES LABELS unit-pure DISCOVERY_TIMEOUT 60)
gtest_discover_tests(segway_unit_tests TEST_FILTER "Robustness.*:Envelope.*:RiderStudy.*" TEST_LIST segway_unit_tests_slow
                     PROPERTIES LABELS unit-pure-slow DISCOVERY_TIMEOUT 60)

# Identification (common/identify and segway-analysis identify's run readers): closed-loop runs
# of the CVODE plant fitted in both stages; tens of seconds, so with the slow studies.
add_executable(segway_identify_tests test_identify.cpp)
target_link_libraries(segway_identify_tests PRIVATE segway_run_file segway::studies GTest::gtest_main)
target_include_directories(segway_identify_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
gtest_discover_tests(segway_identify_tests PROPERTIES LABELS unit-pure-slow DISCOVERY_TIMEOUT 60)

# docs/config.md is generated from the key declarations: fail when it drifts from them.
add_test(NAME ConfigDocsUpToDate
         COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:segway-config> -DDOC=${PROJECT_SOURCE_DIR}/docs/config.md
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/config.md.generated -P ${CMAKE_CURRENT_SOURCE_DIR}/check_config_docs.cmake)
set_tests_properties(ConfigDocsUpToDate PROPERTIES LABELS unit-pure)

# segway::mcap against the field's own reader, @mcap/core (tests/clients, `npm ci --prefix
# tests/clients`): the sample files open in it with their topics and counts, and the check
# fails on a flipped byte in a chunk, a truncated file and an expectation not met.
add_executable(mcap_sample_writer mcap_sample_writer.cpp)
target_link_libraries(mcap_sample_writer PRIVATE segway::mcap segway_warnings)
foreach(mode accept refuse)
  if(mode STREQUAL "accept")
    set(name McapFileOpensInTheFieldsReader)
  else()
    set(name McapFieldsReaderRefusesABrokenFile)
  endif()
  add_test(NAME ${name}
           COMMAND ${CMAKE_COMMAND} -DNODE=${SEGWAY_NODE} -DWRITER=$<TARGET_FILE:mcap_sample_writer>
                   -DCHECK=${PROJECT_SOURCE_DIR}/tests/clients/mcap_check.mjs -DOUT=${CMAKE_CURRENT_BINARY_DIR}/mcap_${mode}
                   -DMODE=${mode} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_mcap_fields_reader.cmake)
  set_tests_properties(${name} PROPERTIES LABELS unit-pure)
endforeach()

if(SEGWAY_BUILD_DDS)
  # The services' pure parts (the gate, the latch, the monitor, the simulated backend, the
  # runtime's config search and outcomes), with the same allocation counter. Their DDS side is
  # in tests/dds, the serial backend over a pty in tests/pty.
  add_executable(segway_service_unit_tests test_safety_monitor.cpp test_command_gate.cpp test_safe_stop_latch.cpp
                                           test_simulated_plant.cpp test_service.cpp)
  target_link_libraries(segway_service_unit_tests PRIVATE segway_alloc_counter segway_controller_node
                        segway_supervisor_node segway_plant_node util GTest::gtest_main)
  target_compile_definitions(segway_service_unit_tests PRIVATE SEGWAY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(segway_service_unit_tests PROPERTIES LABELS unit-pure DISCOVERY_TIMEOUT 60)
endif()

# The systemd units hold on several hosts (deploy/systemd/README.md).
add_test(NAME SystemdUnitsHaveNoCrossHostDependencies
         COMMAND ${CMAKE_COMMAND} -DDIR=${PROJECT_SOURCE_DIR}/deploy/systemd -P ${CMAKE_CURRENT_SOURCE_DIR}/check_systemd_units.cmake)
set_tests_properties(SystemdUnitsHaveNoCrossHostDependencies PROPERTIES LABELS unit-pure)

# The numbers README.md and docs/ state about the project's results match the generated files
# they come from (docs/figures/*), and every table of results names its source or its date.
add_test(NAME DocsFiguresMatchTheirSources
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/check_figures.py --root ${PROJECT_SOURCE_DIR}
                 --analysis $<TARGET_FILE:segway-analysis>)
set_tests_properties(DocsFiguresMatchTheirSources PROPERTIES LABELS unit-pure)
# ... and the check fails on a figure that no longer matches (the README's old "≥ 0.97"
# basin, as 0.970), and on a results table without a marker.
add_test(NAME DocsFiguresCheckRefusesAWrongFigure
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/check_figures.py --root ${PROJECT_SOURCE_DIR}
                 --analysis $<TARGET_FILE:segway-analysis>
                 --mutate README.md "0.957–0.981 for every" "0.970–0.981 for every"
                 --mutate docs/faults.md "<!-- figures: faults docs/figures/faults.json -->" "")
set_tests_properties(DocsFiguresCheckRefusesAWrongFigure PROPERTIES LABELS unit-pure
                     PASS_REGULAR_EXPRESSION "docs/faults.md:[0-9]+: a table of numbers with no marker[^\n]*\nREADME.md:[0-9]+: [^\n]*docs say 0.970, the source says 0.9568")

# The run reports (tools/dev/bench_loop.py, tools/dev/summarize.py) claim nothing of a loop that did
# not run, and print '-' for a figure nobody measured.
add_test(NAME ReportsClaimNothingOfARunThatDidNotRun
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/scripts/test_reports.py ${PROJECT_SOURCE_DIR})
set_tests_properties(ReportsClaimNothingOfARunThatDidNotRun PROPERTIES LABELS unit-pure)

# segway-analysis refuses a bad box and a --plant-set that is no model key, exit 2, naming it.
add_test(NAME AnalysisRefusesABadBoxNamingIt
         COMMAND sh -c "$<TARGET_FILE:segway-analysis> robustness --box 1.5 --no-basin 2>&1; echo exit=$?")
set_tests_properties(AnalysisRefusesABadBoxNamingIt PROPERTIES LABELS unit-pure
                     PASS_REGULAR_EXPRESSION "--box: a fraction in \\(0, 1\\)[^\n]*\nexit=2")
add_test(NAME AnalysisRefusesAPlantSetThatIsNoModelKey
         COMMAND sh -c "$<TARGET_FILE:segway-analysis> transient --saturate --plant-set plant.serial.device=/dev/null 2>&1; echo exit=$?")
set_tests_properties(AnalysisRefusesAPlantSetThatIsNoModelKey PROPERTIES LABELS unit-pure
                     PASS_REGULAR_EXPRESSION "--plant-set plant.serial.device=/dev/null: only the model's plant[^\n]*\nexit=2")

# The ROS 2 interface package (idl/ros2/segway) has the IDL's fields, in order, with the same
# wire types and constants: the same type names and CDR layout on the wire (and a changed field
# is caught: --self-test).
add_test(NAME Ros2MessagesMatchTheIdl
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/scripts/check_ros2_msgs.py --root ${PROJECT_SOURCE_DIR} --self-test)
set_tests_properties(Ros2MessagesMatchTheIdl PROPERTIES LABELS unit-pure)

# The math's layers (common/CMakeLists.txt): no include cycle between control and analysis, no
# DDS, config or logging inside them (and a forbidden include is caught: --self-test).
add_test(NAME MathLayersIncludeOnlyTheLayersBelow
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/scripts/check_layers.py --root ${PROJECT_SOURCE_DIR} --self-test)
set_tests_properties(MathLayersIncludeOnlyTheLayersBelow PROPERTIES LABELS unit-pure)
