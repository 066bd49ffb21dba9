# Installs the build tree's nmd (cmake --install) into a fresh prefix, then
# configures, builds and runs tests/nmd/infer/consumer against it with find_package(nmd).
# -DBUILD=<nmd build dir> -DSOURCE=<consumer dir> -DWORK=<scratch dir> -DMODEL=<checkpoint>
file(REMOVE_RECURSE ${WORK})
include(${CMAKE_CURRENT_LIST_DIR}/../../cmake/run.cmake)
run(${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/prefix)
run(${CMAKE_COMMAND} -S ${SOURCE} -B ${WORK}/build -DCMAKE_BUILD_TYPE=Release
    -DCMAKE_PREFIX_PATH=${WORK}/prefix)
run(${CMAKE_COMMAND} --build ${WORK}/build)
run(${WORK}/build/consumer_c ${MODEL})
run(${WORK}/build/consumer_cpp ${MODEL})
