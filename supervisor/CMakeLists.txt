find_package(nlohmann_json REQUIRED)
add_library(segway_supervisor_node safety_monitor.cpp supervisor_node.cpp)
target_include_directories(segway_supervisor_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(segway_supervisor_node PUBLIC segway::analysis segway::control segway::config segway::dds segway::idl segway::loop segway::runtime
                      segway::timing PRIVATE nlohmann_json::nlohmann_json segway_warnings)

add_executable(segway-supervisor main.cpp)
target_link_libraries(segway-supervisor PRIVATE segway_supervisor_node segway_warnings)
