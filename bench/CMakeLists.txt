find_package(benchmark REQUIRED)
add_executable(segway_bench bench_core.cpp)
target_link_libraries(segway_bench PRIVATE segway::studies segway::mcap benchmark::benchmark)

add_executable(udp_pingpong udp_pingpong.cpp)
target_link_libraries(udp_pingpong PRIVATE segway::rt segway::timing CLI11::CLI11)

if(SEGWAY_BUILD_DDS)
  add_executable(dds_pingpong dds_pingpong.cpp)
  target_link_libraries(dds_pingpong PRIVATE segway::dds segway::idl segway::rt segway::timing CLI11::CLI11)
endif()

add_executable(wakeup_latency wakeup_latency.cpp)
target_link_libraries(wakeup_latency PRIVATE segway::rt segway::timing CLI11::CLI11)
