# Configures, builds and runs tests/nmd/infer/subproject: nmd as a sub-project
# of a game, with Eigen the only dependency to be found.
# -DSOURCE=<nmd source dir> -DWORK=<scratch dir> -DMODEL=<checkpoint>
file(REMOVE_RECURSE ${WORK})
include(${CMAKE_CURRENT_LIST_DIR}/../../cmake/run.cmake)
set(hidden)
foreach(pkg OpenMP spdlog cxxopts Catch2 OpenSSL Threads)
  list(APPEND hidden -DCMAKE_DISABLE_FIND_PACKAGE_${pkg}=ON)
endforeach()
run(${CMAKE_COMMAND} -S ${SOURCE}/tests/nmd/infer/subproject -B ${WORK}
    -DCMAKE_BUILD_TYPE=Release -DNMD_SOURCE=${SOURCE} ${hidden})
run(${CMAKE_COMMAND} --build ${WORK} -j 2)
run(${WORK}/game_c ${MODEL})
run(${WORK}/game_cpp ${MODEL})
