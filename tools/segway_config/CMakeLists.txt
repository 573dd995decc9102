add_executable(segway-config main.cpp)
target_link_libraries(segway-config PRIVATE segway::config CLI11::CLI11 segway_warnings)
include(GNUInstallDirs)
install(TARGETS segway-config RUNTIME DESTINATION ${SEGWAY_INSTALL_BINDIR})
