# Tests of nmd::model. test_model runs the shipping float build; test_model_f64 runs the
# one-iteration comparison with PyTorch (and the finite-difference checks of the
# model's own ops) in double, where the tolerances can be tight.
nmd_add_test(test_model
  SOURCES sampler_test.cpp model_test.cpp train_step_test.cpp
  LIBS nmd::model)
nmd_add_test(test_model_f64
  SOURCES train_step_test.cpp losses_test.cpp foot_kinematics_test.cpp
  LIBS nmd::model_f64)
