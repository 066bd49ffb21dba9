# nmd::io: BVH, quaternions and skeletons, data sets, checkpoint files.
add_library(nmd_io
  src/bvh.cpp
  src/features.cpp
  src/kinematics.cpp
  src/mirror.cpp
  src/resample.cpp
  src/rotation.cpp
  src/skeleton.cpp
  src/safetensors.cpp
  src/data_path.cpp
  src/dataset.cpp
  src/dataset_cache.cpp
  src/dataset_labels.cpp
  src/dataset_read.cpp
  src/model_data.cpp
  src/rig.cpp
  src/csv.cpp
  src/joint_map.cpp
  src/retarget.cpp
)
add_library(nmd::io ALIAS nmd_io)
target_include_directories(nmd_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(nmd_io PUBLIC nmd::core PRIVATE nmd::options)
# The data location falls back to ../shared/data beside this checkout; the data
# set builder reads and converts takes on the OpenMP threads.
set_source_files_properties(src/data_path.cpp PROPERTIES
  COMPILE_DEFINITIONS "NMD_SOURCE_DIR=\"${PROJECT_SOURCE_DIR}\"")
if(NMD_OPENMP)
  target_link_libraries(nmd_io PRIVATE OpenMP::OpenMP_CXX)
endif()
