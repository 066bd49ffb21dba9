# nmd::view: self-contained HTML viewer pages (docs/viewer.md). The page
# template is compiled in; the three.js bundle is read at run time from the
# path built by tools/viewer (overridable with $NMD_VIEWER_BUNDLE or --bundle).
set(NMD_VIEWER_TEMPLATE ${PROJECT_SOURCE_DIR}/tools/viewer/src/page.html)
set(NMD_VIEWER_TEMPLATE_INC ${CMAKE_CURRENT_BINARY_DIR}/generated/page_template.inc)
add_custom_command(OUTPUT ${NMD_VIEWER_TEMPLATE_INC}
  COMMAND ${CMAKE_COMMAND} -DIN=${NMD_VIEWER_TEMPLATE} -DOUT=${NMD_VIEWER_TEMPLATE_INC}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_template.cmake
  DEPENDS ${NMD_VIEWER_TEMPLATE} ${CMAKE_CURRENT_SOURCE_DIR}/embed_template.cmake
  COMMENT "Embedding the viewer page template")
add_library(nmd_view STATIC src/page.cpp ${NMD_VIEWER_TEMPLATE_INC})
add_library(nmd::view ALIAS nmd_view)
target_include_directories(nmd_view PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_include_directories(nmd_view PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_definitions(nmd_view PRIVATE
  NMD_VIEWER_BUNDLE_DEFAULT="${PROJECT_BINARY_DIR}/viewer/nmd-viewer.js")
target_link_libraries(nmd_view PUBLIC nmd::io PRIVATE nmd::options)
