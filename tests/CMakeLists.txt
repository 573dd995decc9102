# Node.js runs the field's own clients in the tests (tests/clients: @mcap/core, Foxglove's
# WebSocket client and CDR decoder, a browser through puppeteer-core): tools/dev/install-deps.sh
# installs it and the npm packages. A test that needs it fails saying so when it is missing.
find_program(SEGWAY_NODE node)
add_subdirectory(unit)
add_subdirectory(hardware)
if(SEGWAY_BUILD_DDS)
  add_subdirectory(dds)
  add_subdirectory(pty)
  add_subdirectory(integration)
endif()
