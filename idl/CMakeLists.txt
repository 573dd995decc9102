# Topic types: fastddsgen runs at build time into the build tree; nothing generated is
# committed. segway_idl is the library every service links.
find_program(FASTDDSGEN fastddsgen REQUIRED)
set(SEGWAY_IDL ${CMAKE_CURRENT_SOURCE_DIR}/segway.idl)
set(GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(GEN_SOURCES ${GEN_DIR}/segway.cxx ${GEN_DIR}/segwayPubSubTypes.cxx)
set(GEN_HEADERS ${GEN_DIR}/segway.h ${GEN_DIR}/segwayPubSubTypes.h)
add_custom_command(
  OUTPUT ${GEN_SOURCES} ${GEN_HEADERS}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${GEN_DIR}
  COMMAND ${FASTDDSGEN} -replace -d ${GEN_DIR} ${SEGWAY_IDL} > ${GEN_DIR}/fastddsgen.log
  DEPENDS ${SEGWAY_IDL}
  COMMENT "fastddsgen segway.idl"
  VERBATIM)
add_library(segway_idl ${GEN_SOURCES})
add_library(segway::idl ALIAS segway_idl)
target_include_directories(segway_idl SYSTEM PUBLIC ${GEN_DIR})
target_link_libraries(segway_idl PUBLIC fastrtps fastcdr)
