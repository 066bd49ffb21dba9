# nmd::transfer: whole BVH clips through the inference library (the adapter
# between io's motions and nmd::infer's frames), for nmd transfer, encode, eval.
add_library(nmd_transfer
  src/pairs.cpp
  src/rig.cpp
  src/stylizer.cpp
)
add_library(nmd::transfer ALIAS nmd_transfer)
target_include_directories(nmd_transfer PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(nmd_transfer PUBLIC nmd::infer nmd::io PRIVATE nmd::options)
