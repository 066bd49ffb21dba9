# Checks `nmd convert` from outside: run with -DNMD=<nmd binary> -DIN=<bvh>
# -DOUT=<scratch folder> -P convert_test.cmake. Without options the output
# converts to a byte-identical file; --fps 30 --mirror writes 30 fps; bad
# usage exits 2 and a missing file exits 1 with a message naming it.
file(MAKE_DIRECTORY ${OUT})
function(run expect_code)
  execute_process(COMMAND ${NMD} convert ${ARGN} RESULT_VARIABLE code OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT code EQUAL expect_code)
    message(FATAL_ERROR "nmd convert ${ARGN}: exit ${code}, expected ${expect_code}\n${out}${err}")
  endif()
  set(last_err "${err}" PARENT_SCOPE)
endfunction()

run(0 ${IN} ${OUT}/a.bvh)
run(0 ${OUT}/a.bvh ${OUT}/b.bvh)
file(SHA256 ${OUT}/a.bvh ha)
file(SHA256 ${OUT}/b.bvh hb)
if(NOT ha STREQUAL hb)
  message(FATAL_ERROR "converting the converted file changed it")
endif()

run(0 ${IN} ${OUT}/c.bvh --fps 30 --mirror)
file(STRINGS ${OUT}/c.bvh frame_time REGEX "^Frame Time:")
if(NOT frame_time STREQUAL "Frame Time: 0.03333333333333333")
  message(FATAL_ERROR "--fps 30 wrote '${frame_time}'")
endif()

run(2 ${IN})
run(2 ${IN} ${OUT}/d.bvh --fps 0)
run(1 ${OUT}/missing.bvh ${OUT}/d.bvh)
if(NOT last_err MATCHES "missing.bvh: cannot open")
  message(FATAL_ERROR "the error does not name the file: ${last_err}")
endif()
