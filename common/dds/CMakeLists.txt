# segway_dds: RAII owner of Fast DDS entities, QoS from XML profiles, counting listeners.
add_library(segway_dds participant.cpp)
add_library(segway::dds ALIAS segway_dds)
target_include_directories(segway_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(segway_dds PUBLIC fastrtps fastcdr segway::logging PRIVATE segway_warnings)
