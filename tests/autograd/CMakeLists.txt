# Tests of nmd::autograd, linked against its double build (nmd_autograd_f64) so the
# gradient checks and the PyTorch comparisons run at tight tolerances.
nmd_add_test(test_autograd
  SOURCES ops_test.cpp ops_torch_test.cpp tape_test.cpp optim_test.cpp alloc_test.cpp
  LIBS nmd::autograd_f64)
