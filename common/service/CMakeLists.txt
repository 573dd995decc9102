# segway_service: options, config loading, logging and signals shared by the three services.
add_library(segway_service service.cpp)
add_library(segway::service ALIAS segway_service)
target_include_directories(segway_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(segway_service PUBLIC segway::config segway::logging CLI11::CLI11 PRIVATE segway_warnings)
