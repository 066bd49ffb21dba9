# nmd::model: the NMD model, its losses, the batch sampler and one two-phase
# training step.
set(NMD_MODEL_SOURCES
  src/config.cpp
  src/foot_kinematics.cpp
  src/losses.cpp
  src/model.cpp
  src/sampler.cpp
  src/train_step.cpp
)
add_library(nmd_model ${NMD_MODEL_SOURCES})
add_library(nmd::model ALIAS nmd_model)
target_include_directories(nmd_model PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(nmd_model PUBLIC nmd::layers nmd::autograd PRIVATE nmd::options)

# The same model in double (Scalar = double) over nmd::layers_f64, so the test
# against PyTorch's float64 iteration runs at tight tolerance. Tests only; a
# binary that links it with nmd::model fails to link (autograd/tape.hpp).
if(NMD_BUILD_TESTS)
  add_library(nmd_model_f64 STATIC ${NMD_MODEL_SOURCES})
  add_library(nmd::model_f64 ALIAS nmd_model_f64)
  target_include_directories(nmd_model_f64 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(nmd_model_f64 PUBLIC nmd::layers_f64 PRIVATE nmd::options)
endif()
