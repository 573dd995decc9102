find_package(GTest REQUIRED)
find_package(nlohmann_json REQUIRED)
include(GoogleTest)

set(SEGWAY_TEST_OUT ${CMAKE_BINARY_DIR}/test-output)
file(MAKE_DIRECTORY ${SEGWAY_TEST_OUT})

# Each case runs the real processes on its own DDS domain.
function(segway_integration_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE segway::studies segway::config segway::dds segway::idl
                        nlohmann_json::nlohmann_json GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  target_compile_definitions(${name} PRIVATE
    SEGWAY_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SEGWAY_TEST_OUT="${SEGWAY_TEST_OUT}"
    SEGWAY_PLANT_BIN="$<TARGET_FILE:segway-plant>"
    SEGWAY_CONTROLLER_BIN="$<TARGET_FILE:segway-controller>"
    SEGWAY_SUPERVISOR_BIN="$<TARGET_FILE:segway-supervisor>"
    SEGWAY_BOARD_SIM_BIN="$<TARGET_FILE:segway-board-sim>"
    SEGWAY_DRIVE_BIN="$<TARGET_FILE:segway-drive>"
    SEGWAY_BRIDGE_BIN="$<TARGET_FILE:segway-bridge>"
    SEGWAY_REPLAY_BIN="$<TARGET_FILE:segway-replay>"
    SEGWAY_ANALYSIS_BIN="$<TARGET_FILE:segway-analysis>"
    SEGWAY_NODE_BIN="${SEGWAY_NODE}")
  add_dependencies(${name} segway-plant segway-controller segway-supervisor segway-board-sim segway-drive segway-bridge segway-replay segway-analysis)
endfunction()

segway_integration_test(segway_integration_tests test_bad_input.cpp)
gtest_discover_tests(segway_integration_tests PROPERTIES LABELS integration TIMEOUT 120 DISCOVERY_TIMEOUT 60)

# The real-time loop: these cases have the two cores to themselves (RUN_SERIAL), so that
# their timing says something. Label integration-rt: selected by -L integration and -L rt.
segway_integration_test(segway_loop_tests test_loop.cpp)
gtest_discover_tests(segway_loop_tests PROPERTIES LABELS integration-rt TIMEOUT 180 RUN_SERIAL TRUE DISCOVERY_TIMEOUT 60)

# A plant that differs from the controller's model (--plant-set, a rider step): real time, serial.
# Label integration-rt-model: selected by -L integration and -L rt; deploy/test.sh leaves it out
# under TSan (the rider's cross-thread state is TSan-tested in ControlPath.*; these 12 runs of
# 6-10 s are the model's, and take TSan minutes).
segway_integration_test(segway_mismatch_tests test_mismatch.cpp test_drive.cpp test_identify_loop.cpp)
target_link_libraries(segway_mismatch_tests PRIVATE yaml-cpp)
gtest_discover_tests(segway_mismatch_tests PROPERTIES LABELS integration-rt-model TIMEOUT 240 RUN_SERIAL TRUE
                     DISCOVERY_TIMEOUT 60)

# Faults with the real processes (hot standby, restarts, hostile traffic): real-time too, so
# serial. One label, integration-rt-faults, so that -L integration, -L rt and -L faults all
# select them (tools/dev/faults.sh runs -L faults and collects the fault table).
segway_integration_test(segway_fault_tests test_faults.cpp test_config_digest.cpp)
target_link_libraries(segway_fault_tests PRIVATE segway_garbage_flood)
gtest_discover_tests(segway_fault_tests PROPERTIES LABELS integration-rt-faults TIMEOUT 180 RUN_SERIAL TRUE
                     DISCOVERY_TIMEOUT 60)

# The serial hardware path: the board emulator on a pty, the plant as the serial bridge, the
# controller and the supervisor (docs/hardware.md). Faults of that path, so the same label.
segway_integration_test(segway_serial_tests test_serial.cpp)
gtest_discover_tests(segway_serial_tests PROPERTIES LABELS integration-rt-faults TIMEOUT 180 RUN_SERIAL TRUE
                     DISCOVERY_TIMEOUT 60)

# Across three network namespaces (deploy/hosts.sh): root only, skipped elsewhere. Real time,
# so serial. Label integration-netns: selected by -L integration (CI) and -L netns.
segway_integration_test(segway_netns_tests test_netns.cpp)
gtest_discover_tests(segway_netns_tests PROPERTIES LABELS integration-netns TIMEOUT 180 RUN_SERIAL TRUE
                     DISCOVERY_TIMEOUT 60)

# Discovery through a Fast DDS discovery server (fastdds-tools), on loopback, with a server
# restart: a fault of the deployment, so the faults label (and real time: serial).
segway_integration_test(segway_discovery_tests test_discovery.cpp)
gtest_discover_tests(segway_discovery_tests PROPERTIES LABELS integration-rt-faults TIMEOUT 180 RUN_SERIAL TRUE
                     DISCOVERY_TIMEOUT 60)

# DDS Security with the real processes (the PKI made by deploy/security/make-pki.sh): real
# time, so serial; label integration-rt-security (selected by -L integration and -L security).
segway_integration_test(segway_security_tests test_security.cpp)
gtest_discover_tests(segway_security_tests PROPERTIES LABELS integration-rt-security TIMEOUT 180 RUN_SERIAL TRUE
                     DISCOVERY_TIMEOUT 60)

# The Debian package of a host: built with cpack and installed into a scratch root
# (deploy/package.sh --check-only): executables, config with its QoS file, units, PKI script.
add_test(NAME Package.TheDebianPackageInstallsIntoAScratchRootAndRuns
         COMMAND sh -c "cpack -G DEB -B '${CMAKE_BINARY_DIR}/package-test' --config '${CMAKE_BINARY_DIR}/CPackConfig.cmake' >/dev/null && '${PROJECT_SOURCE_DIR}/deploy/package.sh' --check-only \"$(ls -t '${CMAKE_BINARY_DIR}'/package-test/segway-rt_*.deb | head -1)\""
         WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(Package.TheDebianPackageInstallsIntoAScratchRootAndRuns PROPERTIES LABELS integration-package TIMEOUT 300)

# The soak (tools/dev/soak.sh, issue 17's short form): three minutes of the loop with hot standby
# and a fault every ~10 s, every kind at least once; the test is its verdict (no fall, no
# unexpected SAFE_STOP, every period accounted for, every process's RSS and fds flat). Real
# time, so serial; label integration-rt-soak. deploy/test.sh leaves it out under the
# sanitizers: their allocators' quarantine grows RSS by design, and the per-fault cases run there.
add_test(NAME Soak.ThreeMinutesOfRandomFaultsHoldWithEveryPeriodAccountedFor
         COMMAND ${PROJECT_SOURCE_DIR}/tools/dev/soak.sh --minutes 3 --mean-interval 10 --seed 1 --domain 230
                 --bin ${CMAKE_BINARY_DIR} --out ${SEGWAY_TEST_OUT}/soak --log-level warn)
set_tests_properties(Soak.ThreeMinutesOfRandomFaultsHoldWithEveryPeriodAccountedFor PROPERTIES
                     LABELS integration-rt-soak TIMEOUT 420 RUN_SERIAL TRUE)
# The same on the serial path: the bridge and the board emulator on a pty, with the serial kinds
# (a corrupt-frame burst, a board disconnect: an expected SAFE_STOP, a new board and the
# operator's reset). The emulated board shares this VM's two vCPUs, which the host now and then
# does not run for 5-15 ms, and a 50 ms hole in the pty's delivery has been seen (docs/faults.md,
# the serial soak, items 4-5): the bridge waits 200 periods for a frame here, as the serial cases
# do under a sanitizer, not the 5 a board with its own MCU gets. What this soak is for is the
# serial kinds among the others, the counters and the resources; how soon a silent board is
# noticed is SerialBackend.*'s to test.
add_test(NAME Soak.ThreeMinutesOfRandomFaultsOnTheSerialPathHold
         COMMAND ${PROJECT_SOURCE_DIR}/tools/dev/soak.sh --minutes 3 --mean-interval 10 --seed 1 --domain 231
                 --plant serial --set plant.serial.frame_timeout_periods=200
                 --bin ${CMAKE_BINARY_DIR} --out ${SEGWAY_TEST_OUT}/soak-serial --log-level warn)
set_tests_properties(Soak.ThreeMinutesOfRandomFaultsOnTheSerialPathHold PROPERTIES
                     LABELS integration-rt-soak TIMEOUT 420 RUN_SERIAL TRUE)

# The bridge with the real loop and real clients (Node: Foxglove's client, @mcap/core, a browser).
segway_integration_test(segway_bridge_tests test_bridge.cpp test_ros2.cpp)
target_link_libraries(segway_bridge_tests PRIVATE segway_bridge_node)  # Recorder.*, in the test's process
gtest_discover_tests(segway_bridge_tests PROPERTIES LABELS integration-rt TIMEOUT 180 RUN_SERIAL TRUE DISCOVERY_TIMEOUT 60)
