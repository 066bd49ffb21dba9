# Tests of nmd::transfer: whole clips through nmd::infer on a tiny saved model.
# (nmd::train only writes the test's checkpoint.)
nmd_add_test(test_transfer
  SOURCES batch_test.cpp pairs_test.cpp stylizer_test.cpp root_model_test.cpp
  LIBS nmd::transfer nmd::train)
