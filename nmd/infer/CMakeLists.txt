# nmd::infer: the header-only inference library for game engines (docs/embedding.md),
# over core's kernels and io's header-only safetensors reader: Eigen and the standard
# library alone, no exceptions, RTTI, threads or logging. nmd::c: its C ABI as a shared
# library. The examples run on the shipped model as tests (tests/infer).
add_library(nmd_infer INTERFACE)
add_library(nmd::infer ALIAS nmd_infer)
target_include_directories(nmd_infer INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/io/include>  # safetensors_reader.hpp only
  $<INSTALL_INTERFACE:include>)
target_link_libraries(nmd_infer INTERFACE nmd::core)
set_target_properties(nmd_infer PROPERTIES EXPORT_NAME infer)

add_library(nmd_c SHARED capi/nmd_c.cpp)
add_library(nmd::c ALIAS nmd_c)
target_include_directories(nmd_c PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/capi> $<INSTALL_INTERFACE:include>)
target_link_libraries(nmd_c PRIVATE nmd::infer nmd::options)
target_compile_options(nmd_c PRIVATE -fno-exceptions -fno-rtti)
set_target_properties(nmd_c PROPERTIES
  EXPORT_NAME c OUTPUT_NAME nmd_c VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

find_package(Threads REQUIRED)
option(NMD_BUILD_EXAMPLES "Build the inference examples (C and C++)" ON)
if(NMD_BUILD_EXAMPLES)
  add_executable(nmd_example_c examples/stylise_c.c)
  target_link_libraries(nmd_example_c PRIVATE nmd::c m)
  target_compile_options(nmd_example_c PRIVATE -Wall -Wextra -Wpedantic $<$<BOOL:${NMD_WERROR}>:-Werror>)
  set_target_properties(nmd_example_c PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
  if(NMD_SANITIZE)  # libnmd_c then needs the sanitizer runtime loaded first
    target_compile_options(nmd_example_c PRIVATE -fsanitize=address,undefined)
    target_link_options(nmd_example_c PRIVATE -fsanitize=address,undefined)
  endif()
  add_executable(nmd_example_cpp examples/stylise_cpp.cpp)
  target_link_libraries(nmd_example_cpp PRIVATE nmd::infer nmd::options Threads::Threads)
  target_compile_options(nmd_example_cpp PRIVATE -fno-exceptions -fno-rtti)
endif()

# find_package(nmd) for projects that install us: the headers of nmd::core (with
# Eigen), nmd::infer, and libnmd_c. Off by default when nmd is a subdirectory of
# another project (whose install would otherwise need nmd_c built).
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(nmd_install_default ON)
else()
  set(nmd_install_default OFF)
endif()
option(NMD_INSTALL "Install nmd::infer, libnmd_c and the nmd package config" ${nmd_install_default})
if(NOT NMD_INSTALL)
  return()
endif()
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set_target_properties(nmd_core PROPERTIES EXPORT_NAME core)
install(TARGETS nmd_core nmd_infer nmd_c EXPORT nmdTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/core/include/nmd/core DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/nmd)
install(FILES ${PROJECT_SOURCE_DIR}/io/include/nmd/io/safetensors_reader.hpp
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/nmd/io)
install(DIRECTORY include/nmd DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES capi/nmd_c.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(NMD_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/nmd)
install(EXPORT nmdTargets NAMESPACE nmd:: DESTINATION ${NMD_CMAKE_DIR})
configure_package_config_file(nmdConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/nmdConfig.cmake
  INSTALL_DESTINATION ${NMD_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/nmdConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/nmdConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/nmdConfigVersion.cmake DESTINATION ${NMD_CMAKE_DIR})
