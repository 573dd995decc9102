# The systemd units must work with each service on its own host: no unit Requires=, Wants=,
# BindsTo= or Requisite= another segway unit (that unit is on another machine), and the plant
# waits for its peers on the wire (--wait-for-supervisor) with a match timeout long enough for
# hosts that boot in any order.
file(GLOB units "${DIR}/*.service")
if(NOT units)
  message(FATAL_ERROR "no units in ${DIR}")
endif()
foreach(unit ${units})
  file(STRINGS "${unit}" lines)
  foreach(line ${lines})
    if(line MATCHES "^(Requires|Wants|BindsTo|Requisite|PartOf)=.*segway-")
      message(FATAL_ERROR "${unit}: '${line}' ties this unit to another service's unit, which may be on another host")
    endif()
  endforeach()
endforeach()
file(READ "${DIR}/segway-plant.service" plant)
if(NOT plant MATCHES "--wait-for-supervisor")
  message(FATAL_ERROR "segway-plant.service must wait for its peers on the wire (--wait-for-supervisor)")
endif()
if(NOT plant MATCHES "--match-timeout-ms [0-9][0-9][0-9][0-9][0-9][0-9]")
  message(FATAL_ERROR "segway-plant.service: --match-timeout-ms must allow minutes (hosts boot in any order)")
endif()
message(STATUS "systemd units: no cross-host dependencies")
