# What a host needs, and the Debian package of it (deploy/package.sh; docs/deployment.md).
#   /opt/segway-rt/bin/       segway-plant, segway-controller, segway-supervisor, segway-config,
#                             segway-board-sim, segway-analysis
#   /opt/segway-rt/share/     hosts.sh, security/make-pki.sh
#   /opt/segway-rt/           README.md, idl/README.md, docs/*.md (the units' Documentation=)
#   /etc/segway/segway.yaml   the config, its qos_file pointing at /etc/segway/qos/
#   /etc/segway/qos/          segway_qos.xml, discovery_server.xml
#   /etc/default/segway       this host's own options (SEGWAY_HOST_ARGS), empty
#   /lib/systemd/system/      the units
# Paths are relative to the install prefix; the package's prefix is /.
if(SEGWAY_BUILD_DDS)
  install(TARGETS segway-plant segway-controller segway-supervisor segway-bridge segway-replay segway-drive segway-flood
          RUNTIME DESTINATION ${SEGWAY_INSTALL_BINDIR})
endif()
install(TARGETS segway-analysis RUNTIME DESTINATION ${SEGWAY_INSTALL_BINDIR})

# The shipped config names its QoS file relative to deploy/config/; on a host both are in /etc/segway.
file(READ ${PROJECT_SOURCE_DIR}/deploy/config/segway.yaml segway_yaml)
string(REPLACE "qos_file: ../qos/segway_qos.xml   # relative to this file's folder"
               "qos_file: qos/segway_qos.xml      # relative to this file's folder: /etc/segway/qos/" segway_yaml "${segway_yaml}")
if(NOT segway_yaml MATCHES "qos_file: qos/segway_qos.xml")
  message(FATAL_ERROR "deploy/install.cmake: the qos_file line of deploy/config/segway.yaml changed; update the rewrite")
endif()
file(WRITE ${CMAKE_BINARY_DIR}/package/segway.yaml "${segway_yaml}")
file(WRITE ${CMAKE_BINARY_DIR}/package/segway.default
     "# This host's own options for the segway units, e.g.\n# SEGWAY_HOST_ARGS=\"--address 192.168.10.11\"\nSEGWAY_HOST_ARGS=\"\"\n")
install(FILES ${CMAKE_BINARY_DIR}/package/segway.yaml DESTINATION etc/segway)
install(FILES ${CMAKE_BINARY_DIR}/package/segway.default DESTINATION etc/default RENAME segway)
install(FILES deploy/qos/segway_qos.xml deploy/qos/discovery_server.xml DESTINATION etc/segway/qos)
install(FILES deploy/systemd/segway-plant.service deploy/systemd/segway-controller@.service
              deploy/systemd/segway-supervisor.service deploy/systemd/segway-bridge.service
              DESTINATION lib/systemd/system)
install(PROGRAMS deploy/hosts.sh DESTINATION opt/segway-rt/share)
install(PROGRAMS deploy/security/make-pki.sh DESTINATION opt/segway-rt/share/security)
install(FILES README.md DESTINATION opt/segway-rt)
install(FILES idl/README.md idl/segway.idl DESTINATION opt/segway-rt/idl)
install(FILES docs/deployment.md docs/architecture.md docs/config.md docs/faults.md deploy/systemd/README.md
        DESTINATION opt/segway-rt/docs)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME segway-rt)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "segway-rt maintainers <maintainers@invalid>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Real-time control of a two-link flexible segway over Fast DDS")
set(CPACK_PACKAGING_INSTALL_PREFIX /)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)  # Depends: from the executables' libraries (Fast DDS, CVODE, ...)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "openssl, iproute2")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "fastdds-tools")
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
# /etc files are the host's: dpkg keeps a changed one on upgrade.
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${PROJECT_SOURCE_DIR}/deploy/debian/conffiles)
include(CPack)
