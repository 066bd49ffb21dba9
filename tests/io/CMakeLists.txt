# Tests of nmd::io (added with the folder's first test).
# The checkpoint reader core built as an embedding engine would: no exceptions, no RTTI.
add_library(nmd_io_noexcept_tu OBJECT safetensors_noexcept.cpp)
target_link_libraries(nmd_io_noexcept_tu PRIVATE nmd::io nmd::options)
target_include_directories(nmd_io_noexcept_tu PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_options(nmd_io_noexcept_tu PRIVATE -fno-exceptions -fno-rtti)
nmd_add_test(test_io
  SOURCES
    bvh_test.cpp
    features_test.cpp
    kinematics_test.cpp
    mirror_test.cpp
    resample_test.cpp
    rotation_test.cpp
    safetensors_test.cpp
    dataset_test.cpp
    $<TARGET_OBJECTS:nmd_io_noexcept_tu>
  LIBS nmd::io
)
