# Configures, builds and runs tests/nmd/infer/subproject: nmd as a sub-project
# of a game, with Eigen the only dependency to be found.
# -DSOURCE=<nmd source dir> -DWORK=<scratch dir> -DMODEL=<checkpoint>
file(REMOVE_RECURSE ${WORK})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
endfunction()
set(hidden)
foreach(pkg OpenMP spdlog cxxopts Catch2 OpenSSL Threads)
  list(APPEND hidden -DCMAKE_DISABLE_FIND_PACKAGE_${pkg}=ON)
endforeach()
run(${CMAKE_COMMAND} -S ${SOURCE}/tests/nmd/infer/subproject -B ${WORK}
    -DCMAKE_BUILD_TYPE=Release -DNMD_SOURCE=${SOURCE} ${hidden})
run(${CMAKE_COMMAND} --build ${WORK} -j 2)
run(${WORK}/game_c ${MODEL})
run(${WORK}/game_cpp ${MODEL})
