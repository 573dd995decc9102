add_executable(segway-board-sim main.cpp)
target_link_libraries(segway-board-sim PRIVATE segway::hardware segway::sim segway::service segway::timing segway_plant_scenario CLI11::CLI11
                      segway_warnings)
include(GNUInstallDirs)
install(TARGETS segway-board-sim RUNTIME DESTINATION ${SEGWAY_INSTALL_BINDIR})
