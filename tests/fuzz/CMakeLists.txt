# The config loader under libFuzzer (clang only):
#   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DSEGWAY_FUZZER=ON -DSEGWAY_BUILD_DDS=OFF
add_executable(segway-config-fuzzer config_fuzzer.cpp)
target_include_directories(segway-config-fuzzer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(segway-config-fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(segway-config-fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(segway-config-fuzzer PRIVATE segway::config)
