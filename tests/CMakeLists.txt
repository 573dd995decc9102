add_subdirectory(unit)
if(SEGWAY_BUILD_DDS)
  add_subdirectory(integration)
endif()
