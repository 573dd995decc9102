find_package(nlohmann_json REQUIRED)
add_library(segway_garbage_flood garbage_flood.cpp)
target_include_directories(segway_garbage_flood PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(segway_garbage_flood PUBLIC cxx_std_20)
target_link_libraries(segway_garbage_flood PUBLIC segway::idl PRIVATE segway::timing segway_warnings)

add_executable(segway-flood main.cpp)
target_link_libraries(segway-flood PRIVATE segway_garbage_flood segway::dds segway::idl segway::config segway::runtime
                      segway::timing segway::logging nlohmann_json::nlohmann_json segway_warnings)
