# The viewer script of `nmd view`: tools/viewer/src/viewer.js with three.js,
# bundled by esbuild into one IIFE file, build/viewer/nmd-viewer.js, that the
# pages inline. The npm packages come from tools/install-deps.sh (`npm ci` into
# tools/viewer/node_modules, pinned by package-lock.json), so the build itself
# never goes to the network (docs/viewer.md says why).
find_program(NMD_NODE NAMES node nodejs)
set(NMD_VIEWER_DIR ${CMAKE_CURRENT_SOURCE_DIR})
set(NMD_VIEWER_BUNDLE ${PROJECT_BINARY_DIR}/viewer/nmd-viewer.js)
if(NOT NMD_NODE)
  message(WARNING "node not found: nmd view will have no viewer bundle (run tools/install-deps.sh)")
  return()
endif()
add_custom_command(OUTPUT ${NMD_VIEWER_BUNDLE}
  COMMAND ${CMAKE_COMMAND} -DNODE=${NMD_NODE} -DVIEWER_DIR=${NMD_VIEWER_DIR}
          -DOUT=${NMD_VIEWER_BUNDLE} -P ${NMD_VIEWER_DIR}/bundle.cmake
  DEPENDS ${NMD_VIEWER_DIR}/src/viewer.js ${NMD_VIEWER_DIR}/build.mjs ${NMD_VIEWER_DIR}/package-lock.json
          ${NMD_VIEWER_DIR}/bundle.cmake
  COMMENT "Bundling the viewer script (three.js + esbuild)"
  VERBATIM)
add_custom_target(nmd_viewer_bundle ALL DEPENDS ${NMD_VIEWER_BUNDLE})
