find_package(nlohmann_json REQUIRED)
# The plant's scenarios (a rider step, pushes): pure, shared with the board emulator.
add_library(segway_plant_scenario plant_scenario.cpp)
target_include_directories(segway_plant_scenario PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(segway_plant_scenario PUBLIC segway::model PRIVATE segway_warnings)

# The plant's DDS node and backends, as a library so that tests can drive them too.
add_library(segway_plant_node plant_node.cpp command_gate.cpp plant_backend.cpp serial_backend.cpp)
target_include_directories(segway_plant_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(segway_plant_node PUBLIC segway::sim segway::config segway::dds segway::idl segway::rt
                      segway::runtime segway::timing segway::hardware segway_plant_scenario nlohmann_json::nlohmann_json
                      PRIVATE segway_warnings)

add_executable(segway-plant main.cpp)
target_link_libraries(segway-plant PRIVATE segway_plant_node segway_warnings)
