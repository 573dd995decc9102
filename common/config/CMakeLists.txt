# segway_config: YAML configuration (yaml-cpp) mapped onto the math types.
add_library(segway_config config.cpp)
add_library(segway::config ALIAS segway_config)
target_include_directories(segway_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(segway_config PUBLIC segway::sim PRIVATE yaml-cpp segway_warnings)
