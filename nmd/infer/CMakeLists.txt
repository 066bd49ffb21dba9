# nmd::infer: the header-only inference library for game engines (docs/embedding.md),
# over core's kernels, file reader and checkpoint schema and io's header-only
# safetensors reader: Eigen and the standard library alone, no exceptions, RTTI,
# threads or logging. Its C ABI is nmd/capi. The examples run on the shipped model
# as tests (tests/nmd/infer).
add_library(nmd_infer INTERFACE)
add_library(nmd::infer ALIAS nmd_infer)
target_include_directories(nmd_infer INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/io/include>  # safetensors_reader.hpp and feature_convention.hpp only (header-only)
  $<INSTALL_INTERFACE:include>)
target_link_libraries(nmd_infer INTERFACE nmd::core)
set_target_properties(nmd_infer PROPERTIES EXPORT_NAME infer)

option(NMD_BUILD_EXAMPLES "Build the inference examples (C and C++)" ${nmd_top_level})
if(NMD_BUILD_EXAMPLES)
  find_package(Threads REQUIRED)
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

