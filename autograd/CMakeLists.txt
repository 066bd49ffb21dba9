# nmd::autograd: the tape, the ops with their backward, the optimisers.
set(NMD_AUTOGRAD_SOURCES
  src/tape.cpp
  src/ops.cpp
  src/optim.cpp
)
add_library(nmd_autograd ${NMD_AUTOGRAD_SOURCES})
add_library(nmd::autograd ALIAS nmd_autograd)
target_include_directories(nmd_autograd PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(nmd_autograd PUBLIC nmd::core PRIVATE nmd::options)

# The same sources in double (Scalar = double), for the gradient checks at tight
# tolerance. Only the tests link it; never link it together with nmd::autograd
# (the two define the same symbols with different Scalar types; tape.hpp makes a
# binary that mixes them fail to link).
if(NMD_BUILD_TESTS)
  add_library(nmd_autograd_f64 STATIC ${NMD_AUTOGRAD_SOURCES})
  add_library(nmd::autograd_f64 ALIAS nmd_autograd_f64)
  target_include_directories(nmd_autograd_f64 PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
  target_compile_definitions(nmd_autograd_f64 PUBLIC NMD_SCALAR_DOUBLE)
  target_link_libraries(nmd_autograd_f64 PUBLIC nmd::core PRIVATE nmd::options)
endif()
