# nmd::layers: Linear, LSTM and GRU modules that own their parameters.
add_library(nmd_layers
  src/recurrent.cpp
  src/linear.cpp
  src/lstm.cpp
  src/gru.cpp
)
add_library(nmd::layers ALIAS nmd_layers)
target_include_directories(nmd_layers PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(nmd_layers PUBLIC nmd::autograd PRIVATE nmd::options)
if(NMD_OPENMP)
  target_link_libraries(nmd_layers PUBLIC OpenMP::OpenMP_CXX)
  target_compile_definitions(nmd_layers PUBLIC NMD_HAVE_OPENMP)
endif()

# The same sources in double (Scalar = double) over nmd::autograd_f64, for the
# tests that hold the layers to PyTorch's float64 reference at tight tolerance.
if(NMD_BUILD_TESTS)
  add_library(nmd_layers_f64 STATIC src/recurrent.cpp src/linear.cpp src/lstm.cpp src/gru.cpp)
  add_library(nmd::layers_f64 ALIAS nmd_layers_f64)
  target_include_directories(nmd_layers_f64 PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
  target_link_libraries(nmd_layers_f64 PUBLIC nmd::autograd_f64 PRIVATE nmd::options)
  if(NMD_OPENMP)
    target_link_libraries(nmd_layers_f64 PUBLIC OpenMP::OpenMP_CXX)
    target_compile_definitions(nmd_layers_f64 PUBLIC NMD_HAVE_OPENMP)
  endif()
endif()
