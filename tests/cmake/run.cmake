# run(<command> <args>...): runs a command from a CMake test script and fails
# the test with its output when it exits non-zero. Included by the scripts
# that configure, build and run a consumer project.
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
endfunction()
