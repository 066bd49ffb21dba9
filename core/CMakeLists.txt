# nmd::core: Eigen aliases, errors, the seeded generator and the pure kernels.
# Header-only, so the embeddable inference path can use it without linking anything.
add_library(nmd_core INTERFACE)
add_library(nmd::core ALIAS nmd_core)
target_include_directories(nmd_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(nmd_core INTERFACE Eigen3::Eigen)
target_compile_features(nmd_core INTERFACE cxx_std_17)
