# Fails when docs/config.md differs from `segway-config keys --markdown` (run by ctest).
# -DTOOL=segway-config  -DDOC=docs/config.md  -DOUT=where to write the generated text
execute_process(COMMAND ${TOOL} keys --markdown OUTPUT_VARIABLE generated RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "segway-config keys --markdown failed (${rc})")
endif()
file(WRITE ${OUT} "${generated}")
file(READ ${DOC} committed)
if(NOT generated STREQUAL committed)
  execute_process(COMMAND diff -u ${DOC} ${OUT})
  message(FATAL_ERROR "docs/config.md is out of date with the key declarations; regenerate it:\n"
                      "  segway-config keys --markdown > docs/config.md")
endif()
