# segway_mcap: MCAP files (https://mcap.dev/spec) written and read back, for the recorder, the
# replay tool and the analysis. Bytes in, bytes out: no DDS. zstd chunks (libzstd), CRC32 (zlib).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(ZLIB REQUIRED)

add_library(segway_mcap mcap.cpp)
add_library(segway::mcap ALIAS segway_mcap)
target_include_directories(segway_mcap PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(segway_mcap PUBLIC cxx_std_20)
target_link_libraries(segway_mcap PRIVATE PkgConfig::ZSTD ZLIB::ZLIB segway_warnings)
