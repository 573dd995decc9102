# segway_logging: spdlog set-up (asynchronous) and the JSON-lines event log.
add_library(segway_logging logging.cpp)
add_library(segway::logging ALIAS segway_logging)
target_include_directories(segway_logging PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(segway_logging PUBLIC spdlog::spdlog segway::timing segway::rt PRIVATE segway_warnings)
