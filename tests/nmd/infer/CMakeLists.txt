# Tests of nmd::infer. test_infer: parity with the training-side forward
# (the tape, through nmd::train's checkpoints), the stream, threads, load errors. test_infer_alloc: no call
# allocates or throws after init (its library side builds with -fno-exceptions
# -fno-rtti and Eigen's malloc guard; it links nothing that instantiates Eigen
# otherwise, so the guard is the only flavour of Eigen in the executable).
nmd_add_test(test_infer
  SOURCES parity_test.cpp load_test.cpp style_test.cpp
  LIBS nmd::train nmd::infer)
nmd_add_test(test_infer_alloc
  SOURCES alloc_test.cpp infer_noexcept.cpp
  LIBS nmd::infer)
set_source_files_properties(infer_noexcept.cpp PROPERTIES COMPILE_OPTIONS "-fno-exceptions;-fno-rtti")

# The examples, run on the shipped model (docs/embedding.md).
if(TARGET nmd_example_c)
  set(shipped_model ${PROJECT_SOURCE_DIR}/docs/models/nmd-bandai2.safetensors)
  add_test(NAME "test_infer:example in C" COMMAND nmd_example_c ${shipped_model})
  add_test(NAME "test_infer:example in C++" COMMAND nmd_example_cpp ${shipped_model})
endif()

# An installed nmd works with find_package(nmd). Not in sanitizer builds: the
# consumer is built without the sanitizer runtime the installed library needs.
if(NOT NMD_SANITIZE)
  add_test(NAME "test_infer:install and find_package(nmd)"
    COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR}
            -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer -DWORK=${CMAKE_CURRENT_BINARY_DIR}/install_test
            -DMODEL=${PROJECT_SOURCE_DIR}/docs/models/nmd-bandai2.safetensors
            -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
endif()

# nmd as a sub-project of a game (add_subdirectory) needs Eigen alone: nothing
# else is looked for, only nmd::infer and nmd::c are defined. Not in sanitizer
# builds (the game is built without the sanitizer runtime).
if(NOT NMD_SANITIZE)
  add_test(NAME "test_infer:add_subdirectory with Eigen alone"
    COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/subproject_test
            -DMODEL=${PROJECT_SOURCE_DIR}/docs/models/nmd-bandai2.safetensors
            -P ${CMAKE_CURRENT_SOURCE_DIR}/subproject_test.cmake)
endif()

# The foot lock (infer/foot_lock.hpp) on constructed legs and real set-2 walks;
# nmd::transfer builds the rig from a BVH skeleton.
nmd_add_test(test_foot_lock
  SOURCES foot_lock_test.cpp
  LIBS nmd::transfer)

# nmd_foot_lock through the C ABI (libnmd_c) against nmd transfer's lock.
nmd_add_test(test_capi_foot_lock
  SOURCES capi_foot_lock_test.cpp
  LIBS nmd::c nmd::transfer)

# nmd_stream_batch_* through the C ABI against one nmd_stream per character.
nmd_add_test(test_capi_batch
  SOURCES capi_batch_test.cpp
  LIBS nmd::c)
