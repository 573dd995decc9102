find_package(benchmark REQUIRED)
add_executable(segway_bench bench_core.cpp)
target_link_libraries(segway_bench PRIVATE segway::core benchmark::benchmark)
