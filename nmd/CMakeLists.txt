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

# The same model in double (Scalar = double) over nmd::layers_f64, so the test
# against PyTorch's float64 iteration runs at tight tolerance. Tests only; never
# link it together with nmd::model.
if(NMD_BUILD_TESTS)
  add_library(nmd_model_f64 STATIC ${NMD_MODEL_SOURCES})
  add_library(nmd::model_f64 ALIAS nmd_model_f64)
  target_include_directories(nmd_model_f64 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(nmd_model_f64 PUBLIC nmd::layers_f64 PRIVATE nmd::options)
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

# Sub-libraries, each in a folder of its own: infer (the header-only inference
# library and its C ABI), plot (PNG figures) and eval (classifiers and the
# CRA/SRA protocol) and view (HTML pages playing clips side by side).
add_subdirectory(infer)
add_subdirectory(plot)
add_subdirectory(eval)
add_subdirectory(view)
