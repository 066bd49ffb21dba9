# The NMD model and what runs it; every sub-folder is one target with its own
# include/nmd/<name>/ (docs/architecture.md):
#   infer     nmd::infer     header-only inference (Eigen alone)
#   capi      nmd::c         its C ABI, libnmd_c
#   model     nmd::model     the model, its losses, the batch sampler, one training step
#   train     nmd::train     checkpoints and the training run (resume, progress)
#   transfer  nmd::transfer  whole BVH clips through nmd::infer
#   plot      nmd::plot      PNG figures
#   eval      nmd::eval      classifiers, CRA/SRA protocol, report
#   view      nmd::view      HTML pages that play clips side by side (three.js)
# A game that add_subdirectory's nmd gets infer and capi only (NMD_BUILD_TRAINING off).
add_subdirectory(infer)
add_subdirectory(capi)
if(NMD_BUILD_TRAINING)
  add_subdirectory(model)
  add_subdirectory(train)
  add_subdirectory(transfer)
  add_subdirectory(plot)
  add_subdirectory(eval)
  add_subdirectory(view)
endif()

# find_package(nmd) for projects that install us: the headers of nmd::core (with
# Eigen), nmd::infer, and libnmd_c. Off by default when nmd is a subdirectory of
# another project (whose install would otherwise need nmd_c built).
option(NMD_INSTALL "Install nmd::infer, libnmd_c and the nmd package config" ${nmd_top_level})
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
  ${PROJECT_SOURCE_DIR}/io/include/nmd/io/feature_convention.hpp
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/nmd/io)
install(DIRECTORY infer/include/nmd DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES capi/include/nmd_c.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(NMD_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/nmd)
install(EXPORT nmdTargets NAMESPACE nmd:: DESTINATION ${NMD_CMAKE_DIR})
configure_package_config_file(capi/nmdConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/nmdConfig.cmake
  INSTALL_DESTINATION ${NMD_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/nmdConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/nmdConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/nmdConfigVersion.cmake DESTINATION ${NMD_CMAKE_DIR})
