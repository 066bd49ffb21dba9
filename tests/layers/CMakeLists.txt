# Tests of nmd::layers and of the pure kernels in core/kernels they run. The
# same layer tests also run in double (test_layers_f64) at tight tolerance.
nmd_add_test(test_layers
  SOURCES kernels_test.cpp kernels_noexcept.cpp layers_test.cpp alloc_test.cpp
  LIBS nmd::layers)
# The forward kernels as the inference library builds them.
set_source_files_properties(kernels_noexcept.cpp PROPERTIES COMPILE_OPTIONS "-fno-exceptions;-fno-rtti")
nmd_add_test(test_layers_f64
  SOURCES layers_test.cpp
  LIBS nmd::layers_f64)
