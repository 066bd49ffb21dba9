# nmd::train: whole-model checkpoints (weights, motion data, training state)
# and the training run (schedule, validation, progress, periodic checkpoints,
# exact resume): the model joined to the motion I/O.
add_library(nmd_train
  src/checkpoint.cpp
  src/run.cpp
)
add_library(nmd::train ALIAS nmd_train)
target_include_directories(nmd_train PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(nmd_train PUBLIC nmd::model nmd::io PRIVATE nmd::options)
