# segway-bridge: the fourth service. Reads the loop's topics (writes none), serves them live
# (Foxglove WebSocket protocol and the live page, Boost.Beast) and records them (MCAP).
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json REQUIRED)

# The server and the DDS side as a library, so that tests can drive them too.
add_library(segway_bridge_node bridge_node.cpp ws_server.cpp recorder.cpp)
target_include_directories(segway_bridge_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(segway_bridge_node PUBLIC segway::observe segway::mcap segway::runtime segway::dds segway::idl
                      segway::timing Boost::headers Threads::Threads nlohmann_json::nlohmann_json
                      PRIVATE segway_warnings)

add_executable(segway-bridge main.cpp)
segway_embed(segway-bridge kLivePage ${CMAKE_CURRENT_SOURCE_DIR}/live.html)
target_link_libraries(segway-bridge PRIVATE segway_bridge_node segway_warnings)
