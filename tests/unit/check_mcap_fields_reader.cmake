# Runs tests/clients/mcap_check.mjs, the field's own MCAP reader (@mcap/core), on files that
# mcap_sample_writer writes through segway::mcap (run by ctest).
#   -DNODE=node -DWRITER=mcap_sample_writer -DCHECK=tests/clients/mcap_check.mjs -DOUT=a directory
#   -DMODE=accept: the files open, with the expected topics, counts and compression
#   -DMODE=refuse: the check fails, saying why, on a flipped byte in a chunk, a truncated file
#                  and an expectation the file does not meet
if(NOT NODE)
  message(FATAL_ERROR "node was not found when configuring (find_program(SEGWAY_NODE node)): install Node.js >= 20 and re-run cmake")
endif()
get_filename_component(clients ${CHECK} DIRECTORY)
foreach(package @mcap/core fzstd)
  if(NOT EXISTS ${clients}/node_modules/${package}/package.json)
    message(FATAL_ERROR "${clients}/node_modules has no ${package}: run  npm ci --prefix tests/clients")
  endif()
endforeach()
file(MAKE_DIRECTORY ${OUT})

# Runs a command; fails unless it exits with `expected` (0 or 1) and, when given, its stderr
# matches `pattern`.
function(expect expected pattern)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  string(REPLACE ";" " " command "${ARGN}")
  message("$ ${command}\n${out}${err}")
  if(NOT rc STREQUAL "${expected}")
    message(FATAL_ERROR "exit ${rc}, expected ${expected}: ${command}")
  endif()
  if(pattern AND NOT err MATCHES "${pattern}")
    message(FATAL_ERROR "stderr does not match '${pattern}': ${command}")
  endif()
endfunction()

set(topics --expect-topic rt/segway/state:6000 --expect-topic rt/segway/command:3000
           --expect-topic rt/segway/supervisor_status:1000 --expect-min-chunks 10)
if(MODE STREQUAL "accept")
  expect(0 "" ${WRITER} ${OUT}/sample.mcap)
  expect(0 ": OK \\(10000 messages on 3 channels" ${NODE} ${CHECK} ${OUT}/sample.mcap ${topics} --expect-compression zstd)
  expect(0 "" ${WRITER} ${OUT}/sample-uncompressed.mcap --uncompressed)
  expect(0 ": OK \\(10000 messages on 3 channels" ${NODE} ${CHECK} ${OUT}/sample-uncompressed.mcap ${topics}
         --expect-compression none)
elseif(MODE STREQUAL "refuse")
  expect(0 "" ${WRITER} ${OUT}/flipped.mcap --uncompressed --flip-byte-in-chunk 3)
  expect(1 "flipped.mcap: @mcap/core's McapIndexedReader refused it: Incorrect chunk CRC"
         ${NODE} ${CHECK} ${OUT}/flipped.mcap)
  expect(0 "" ${WRITER} ${OUT}/flipped-zstd.mcap --flip-byte-in-chunk 3)
  expect(1 "flipped-zstd.mcap: @mcap/core's McapIndexedReader refused it: (invalid zstd data|Incorrect chunk CRC)"
         ${NODE} ${CHECK} ${OUT}/flipped-zstd.mcap)
  expect(0 "" ${WRITER} ${OUT}/truncated.mcap --truncate 60)
  expect(1 "truncated.mcap: @mcap/core's McapIndexedReader refused it: Expected MCAP magic"
         ${NODE} ${CHECK} ${OUT}/truncated.mcap)
  expect(0 "" ${WRITER} ${OUT}/sample-refused.mcap)
  expect(1 "expected 5999 messages on rt/segway/state, read 6000\n.*expected every chunk compressed '', found \\[\"zstd\"\\]"
         ${NODE} ${CHECK} ${OUT}/sample-refused.mcap --expect-topic rt/segway/state:5999 --expect-compression none)
else()
  message(FATAL_ERROR "MODE=${MODE}: accept or refuse")
endif()
