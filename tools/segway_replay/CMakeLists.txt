# segway-replay: a recording played back into a domain as its plant published it.
find_package(nlohmann_json REQUIRED)
# A recording read back as the loop's types (also for the analysis of a recorded run).
add_library(segway_recording recording.cpp)
target_include_directories(segway_recording PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(segway_recording PUBLIC segway::idl PRIVATE segway::mcap segway_warnings)

add_executable(segway-replay main.cpp)
target_link_libraries(segway-replay PRIVATE segway_recording segway::dds segway::idl segway::config segway::runtime
                      segway::timing segway::logging nlohmann_json::nlohmann_json segway_warnings)
