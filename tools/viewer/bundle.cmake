# Runs build.mjs (esbuild from tools/viewer/node_modules, installed by
# tools/install-deps.sh) on src/viewer.js: one minified IIFE script, OUT.
# cmake -DNODE=... -DVIEWER_DIR=... -DOUT=... -P bundle.cmake
if(NOT EXISTS ${VIEWER_DIR}/node_modules/esbuild/package.json OR NOT EXISTS ${VIEWER_DIR}/node_modules/three/package.json)
  message(FATAL_ERROR "the viewer's npm packages are missing in ${VIEWER_DIR}/node_modules: "
                      "run bash tools/install-deps.sh (npm ci, pinned by package-lock.json)")
endif()
execute_process(
  COMMAND ${NODE} ${VIEWER_DIR}/build.mjs ${OUT}
  WORKING_DIRECTORY ${VIEWER_DIR}
  RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  file(REMOVE ${OUT})
  message(FATAL_ERROR "esbuild failed (${rc}) on ${VIEWER_DIR}/src/viewer.js")
endif()
