# cmake -DIN=<file> -DOUT=<file.cpp> -DNAME=<identifier> -P embed.cmake
# Writes OUT defining `extern const char segway::embedded::NAME[]` with IN's text, so that a
# file the executables serve (the IDL, the live page) is built in and never looked for at run
# time. A raw string: the text must not contain )segway_embed".
file(READ "${IN}" text)
string(FIND "${text}" ")segway_embed\"" clash)
if(NOT clash EQUAL -1)
  message(FATAL_ERROR "${IN} contains the embedding delimiter )segway_embed\"")
endif()
file(WRITE "${OUT}.tmp" "// Generated from ${IN} by embed.cmake: do not edit.\nnamespace segway::embedded {\nextern const char ${NAME}[];\nconst char ${NAME}[] = R\"segway_embed(${text})segway_embed\";\n}\n")
file(COPY_FILE "${OUT}.tmp" "${OUT}" ONLY_IF_DIFFERENT)
