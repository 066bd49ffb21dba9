# nmd::c: the C ABI of nmd::infer as a shared library, libnmd_c (include/nmd_c.h;
# docs/embedding.md). Built with -fno-exceptions -fno-rtti, symbols hidden but the API.
add_library(nmd_c SHARED src/nmd_c.cpp)
add_library(nmd::c ALIAS nmd_c)
target_include_directories(nmd_c PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
# Portable unless asked: an installed library may run on another CPU.
if(NMD_NATIVE_INSTALL)
  target_link_libraries(nmd_c PRIVATE nmd::infer nmd::options)
else()
  target_link_libraries(nmd_c PRIVATE nmd::infer nmd::warnings)
endif()
target_compile_options(nmd_c PRIVATE -fno-exceptions -fno-rtti)
set_target_properties(nmd_c PROPERTIES
  EXPORT_NAME c OUTPUT_NAME nmd_c VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

