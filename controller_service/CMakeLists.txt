find_package(nlohmann_json REQUIRED)
add_library(segway_controller_node controller_node.cpp drive_input.cpp)
target_include_directories(segway_controller_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(segway_controller_node PUBLIC segway::control segway::config segway::dds segway::idl segway::loop segway::rt segway::timing
                      segway::runtime
                      PRIVATE nlohmann_json::nlohmann_json segway_warnings)

add_executable(segway-controller main.cpp)
target_link_libraries(segway-controller PRIVATE segway_controller_node segway::runtime segway::timing segway_warnings)
