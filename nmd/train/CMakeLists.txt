# nmd::train: whole-model checkpoints (weights, motion data, training state)
# and the training run (schedule, validation, progress, periodic checkpoints,
# exact resume): the model joined to the motion I/O. Data parallel over MPI
# under NMD_MPI; without it, distributed_single.cpp is the one-process stand-in.
if(NMD_MPI)
  set(nmd_distributed_source src/distributed_mpi.cpp)
else()
  set(nmd_distributed_source src/distributed_single.cpp)
endif()
add_library(nmd_train
  src/checkpoint.cpp
  src/distributed_common.cpp
  src/foot_contacts.cpp
  ${nmd_distributed_source}
  src/run.cpp
  src/weight_average.cpp
)
add_library(nmd::train ALIAS nmd_train)
target_include_directories(nmd_train PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(nmd_train PUBLIC nmd::model nmd::io PRIVATE nmd::options)
if(NMD_MPI)
  target_link_libraries(nmd_train PRIVATE MPI::MPI_CXX)
endif()
