find_package(nlohmann_json REQUIRED)
add_library(segway_drive_profile drive_profile.cpp)
target_include_directories(segway_drive_profile PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(segway_drive_profile PUBLIC cxx_std_20)
target_link_libraries(segway_drive_profile PRIVATE segway_warnings)

add_executable(segway-drive main.cpp)
target_link_libraries(segway-drive PRIVATE segway_drive_profile segway::dds segway::idl segway::config segway::runtime
                      segway::timing segway::logging nlohmann_json::nlohmann_json segway_warnings)
