# The board itself (protocol, watchdog, physics, imperfections), shared by the emulator's main
# and the tests.
add_library(segway_board_emulator board_emulator.cpp)
target_include_directories(segway_board_emulator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(segway_board_emulator PUBLIC segway::hardware segway::sim segway::config segway::logging
                      segway::timing segway_plant_scenario PRIVATE segway_warnings)

add_executable(segway-board-sim main.cpp)
target_link_libraries(segway-board-sim PRIVATE segway_board_emulator segway::service CLI11::CLI11 segway_warnings)
include(GNUInstallDirs)
install(TARGETS segway-board-sim RUNTIME DESTINATION ${SEGWAY_INSTALL_BINDIR})
