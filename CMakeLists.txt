cmake_minimum_required(VERSION 3.22)
project(segway_rt VERSION 0.1.0 LANGUAGES C CXX)

# Real-time distributed control of a two-link flexible segway (see README.md).
option(SEGWAY_BUILD_TESTS "Build the GoogleTest unit and integration tests" ON)
option(SEGWAY_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(SEGWAY_BUILD_DDS "Build the DDS services (needs Fast DDS and fastddsgen)" ON)
option(SEGWAY_FUZZER "Build the libFuzzer target of the config loader (clang)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS 6.4 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

# A host is set up as /opt/segway-rt (executables, docs, scripts), /etc/segway (config, QoS,
# security templates) and the systemd units: `cmake --install build --prefix /` or the Debian
# package (cpack -G DEB, deploy/package.sh). The units run /opt/segway-rt/bin.
set(SEGWAY_INSTALL_BINDIR opt/segway-rt/bin)

add_library(segway_warnings INTERFACE)
target_compile_options(segway_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)

add_subdirectory(common)
if(SEGWAY_BUILD_DDS)
  find_package(fastcdr REQUIRED)
  find_package(fastrtps 2.9 REQUIRED)
  add_subdirectory(idl)
  add_subdirectory(plant_service)
  add_subdirectory(controller_service)
  add_subdirectory(supervisor)
  add_subdirectory(bridge_service)
  add_subdirectory(tools/segway_drive)
  add_subdirectory(tools/segway_flood)
  add_subdirectory(tools/segway_replay)
endif()
add_subdirectory(tools/segway_analysis)
add_subdirectory(tools/segway_config)
add_subdirectory(tools/segway_board_sim)

include(deploy/install.cmake)

if(SEGWAY_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SEGWAY_FUZZER)
  add_subdirectory(tests/fuzz)
endif()
if(SEGWAY_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
