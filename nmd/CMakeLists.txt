# nmd::model: the NMD model, its losses, the batch sampler and the trainer.
set(NMD_MODEL_SOURCES
  src/config.cpp
  src/losses.cpp
  src/model.cpp
  src/sampler.cpp
  src/trainer.cpp
)
add_library(nmd_model ${NMD_MODEL_SOURCES})
add_library(nmd::model ALIAS nmd_model)
target_include_directories(nmd_model PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(nmd_model PUBLIC nmd::layers nmd::autograd PRIVATE nmd::options)

# The same model in double (Scalar = double) over nmd_autograd_f64, so the test
# against PyTorch's float64 iteration runs at tight tolerance. Tests only; never
# link it together with nmd::model. The layers have no double build of their own,
# so their sources are compiled in here, read from the nmd_layers target (not
# repeated, so the two lists cannot drift apart).
if(NMD_BUILD_TESTS)
  get_target_property(nmd_layer_sources nmd_layers SOURCES)
  get_target_property(nmd_layer_dir nmd_layers SOURCE_DIR)
  list(TRANSFORM nmd_layer_sources PREPEND "${nmd_layer_dir}/")
  add_library(nmd_model_f64 STATIC ${NMD_MODEL_SOURCES} ${nmd_layer_sources})
  add_library(nmd::model_f64 ALIAS nmd_model_f64)
  target_include_directories(nmd_model_f64 PUBLIC
    ${CMAKE_CURRENT_SOURCE_DIR}/include ${nmd_layer_dir}/include)
  target_link_libraries(nmd_model_f64 PUBLIC nmd::autograd_f64 PRIVATE nmd::options)
  if(NMD_OPENMP)
    target_link_libraries(nmd_model_f64 PUBLIC OpenMP::OpenMP_CXX)
    target_compile_definitions(nmd_model_f64 PUBLIC NMD_HAVE_OPENMP)
  endif()
endif()

# nmd::pipeline: checkpoints of whole models, the training run and whole-clip
# style transfer, i.e. the model joined to the motion I/O.
add_library(nmd_pipeline
  src/checkpoint.cpp
  src/training.cpp
  src/transfer.cpp
)
add_library(nmd::pipeline ALIAS nmd_pipeline)
target_link_libraries(nmd_pipeline PUBLIC nmd::model nmd::io PRIVATE nmd::options)
