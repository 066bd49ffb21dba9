# Tests of nmd::train: checkpoints (round trip, errors, the training state),
# the training run and its exact resume.
nmd_add_test(test_train
  SOURCES run_test.cpp foot_contacts_test.cpp
  LIBS nmd::train)

# Data-parallel nmd train under mpirun (tests/nmd/train/mpi_test.sh): 2 processes
# equal 1, resume across process counts, a killed rank ends the job, a batch
# that cannot be split is refused. The script's `stop` case (SIGTERM to mpirun
# stops the job with a checkpoint) is not registered: on this machine, under
# load, Open MPI's mpirun kills the ranks before process 0 has written its
# checkpoint, so it passes or fails with the load (docs/distributed.md).
# Not under the sanitizers: Open MPI's own leaks and
# its shared-memory transport make ASan reports that are not ours, and each case
# reads the whole of set 2.
if(NMD_MPI AND TARGET nmd AND NOT NMD_SANITIZE)
  find_program(NMD_MPIRUN mpirun REQUIRED)
  foreach(case equivalence resume kill usage)
    add_test(NAME "test_train:mpirun ${case}"
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi_test.sh ${case} $<TARGET_FILE:nmd>
              ${PROJECT_SOURCE_DIR} ${NMD_DEFAULT_DATA_DIR} ${CMAKE_CURRENT_BINARY_DIR}/mpi_test)
    set_tests_properties("test_train:mpirun ${case}" PROPERTIES TIMEOUT 300 RUN_SERIAL ON)
  endforeach()
endif()
