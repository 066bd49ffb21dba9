nmd_add_test(test_core
  SOURCES random_test.cpp error_test.cpp file_test.cpp
  LIBS nmd::core)
