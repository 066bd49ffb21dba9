# Tests of nmd::train: checkpoints (round trip, errors, the training state),
# the training run and its exact resume.
nmd_add_test(test_train
  SOURCES run_test.cpp
  LIBS nmd::train)
