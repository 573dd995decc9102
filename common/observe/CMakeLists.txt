# segway_observe: what the bridge shows and records, pure: the Foxglove WebSocket protocol's
# messages and frames, and the project's IDL text built in (the schema every channel and
# recording carries). No sockets, no DDS.
find_package(nlohmann_json REQUIRED)

# segway_embed(<target> <identifier> <file>): builds <file>'s text into <target> as
# `segway::embedded::<identifier>` (a char array), regenerated when the file changes.
function(segway_embed target name file)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/embedded_${name}.cpp)
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DIN=${file} -DOUT=${out} -DNAME=${name} -P ${PROJECT_SOURCE_DIR}/common/observe/embed.cmake
    DEPENDS ${file} ${PROJECT_SOURCE_DIR}/common/observe/embed.cmake
    COMMENT "embedding ${file}" VERBATIM)
  target_sources(${target} PRIVATE ${out})
endfunction()

add_library(segway_observe foxglove.cpp schema.cpp)
add_library(segway::observe ALIAS segway_observe)
target_include_directories(segway_observe PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(segway_observe PUBLIC cxx_std_20)
target_link_libraries(segway_observe PRIVATE nlohmann_json::nlohmann_json segway_warnings)
segway_embed(segway_observe kSegwayIdl ${PROJECT_SOURCE_DIR}/idl/segway.idl)
