# Writes the page template IN as a C++ raw string literal into OUT
# (cmake -DIN=... -DOUT=... -P embed_template.cmake).
file(READ ${IN} text)
string(FIND "${text}" ")nmd_page\"" clash)
if(NOT clash EQUAL -1)
  message(FATAL_ERROR "${IN} contains the raw string delimiter )nmd_page\"")
endif()
file(WRITE ${OUT} "// Generated from ${IN}; do not edit.\nR\"nmd_page(${text})nmd_page\"\n")
