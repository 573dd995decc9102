# segway_service: options, config loading, logging and signals shared by the three services.
add_library(segway_service service.cpp outcome.cpp)
add_library(segway::service ALIAS segway_service)
target_include_directories(segway_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
find_package(nlohmann_json REQUIRED)
target_link_libraries(segway_service PUBLIC segway::config segway::logging CLI11::CLI11 nlohmann_json::nlohmann_json
                      PRIVATE segway_warnings)
# Where find_config() looks (service.h): the checkout of a build-tree executable, and the
# installed layout <root>/opt/segway-rt/bin -> <root>/etc/segway.
target_compile_definitions(segway_service PRIVATE SEGWAY_SOURCE_TREE="${PROJECT_SOURCE_DIR}"
                           SEGWAY_BUILD_TREE="${PROJECT_BINARY_DIR}" SEGWAY_INSTALLED_BINDIR="${SEGWAY_INSTALL_BINDIR}")

# segway_runtime: the service runtime (runtime.h): what every process on the loop does before
# and after its own logic, and its participant, made once.
if(SEGWAY_BUILD_DDS)
  add_library(segway_runtime runtime.cpp)
  add_library(segway::runtime ALIAS segway_runtime)
  target_link_libraries(segway_runtime PUBLIC segway::service segway::dds PRIVATE segway::idl segway_warnings)
endif()
