# nmd::autograd: the tape, the ops with their backward, the optimisers.
add_library(nmd_autograd
  src/tape.cpp
)
add_library(nmd::autograd ALIAS nmd_autograd)
target_include_directories(nmd_autograd PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(nmd_autograd PUBLIC nmd::core PRIVATE nmd::options)
