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
    joint_map_test.cpp
    labels_test.cpp
    retarget_test.cpp
    dataset_test.cpp
    feature_convention_test.cpp
    grounded_channels_test.cpp
    $<TARGET_OBJECTS:nmd_io_noexcept_tu>
  LIBS nmd::io
)

# `nmd convert` checked from outside, on a real Xia file.
if(TARGET nmd)
  add_test(NAME "test_io:nmd convert round trip"
    COMMAND ${CMAKE_COMMAND} -DNMD=$<TARGET_FILE:nmd> -DIN=${NMD_DEFAULT_DATA_DIR}/xia-test/angry_01_000.bvh
            -DOUT=${CMAKE_CURRENT_BINARY_DIR}/convert_test -P ${CMAKE_CURRENT_SOURCE_DIR}/convert_test.cmake)
endif()
