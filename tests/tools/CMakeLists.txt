# Tests of the nmd program from outside: hostile inputs and outputs refused
# with the right exit code and message.
if(TARGET nmd)
  add_test(NAME "test_tools:hostile inputs and outputs are refused"
    COMMAND ${CMAKE_COMMAND} -DNMD=$<TARGET_FILE:nmd> -DREPO=${PROJECT_SOURCE_DIR}
            -DDATA=${NMD_DEFAULT_DATA_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/hostile
            -P ${CMAKE_CURRENT_SOURCE_DIR}/hostile_test.cmake)
  # The generated corpus (docs/reliability.md): every file option of every
  # command against folders, FIFOs and devices, crafted checkpoints, BVH and
  # CSV files. AddressSanitizer reserves terabytes of address space, so the
  # memory limit of each command applies outside the sanitizer build only.
  set(limit "")
  if(NMD_SANITIZE)
    set(limit --no-memory-limit)
  endif()
  add_test(NAME "test_tools:hostile corpus"
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/hostile_corpus.py --nmd $<TARGET_FILE:nmd>
            --repo ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/hostile-corpus ${limit})
  set_tests_properties("test_tools:hostile corpus" PROPERTIES
    ENVIRONMENT "NMD_DATA=${NMD_DEFAULT_DATA_DIR}" TIMEOUT 900)
  # The signal test reads the Bandai-Namco set three times (about 3 minutes in
  # Release): slow, so, like the tests tagged [slow], not in the sanitizer build.
  if(NOT NMD_SANITIZE)
    add_test(NAME "test_tools:SIGINT and SIGTERM stop train and transfer --pairs"
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/signal_test.py --nmd $<TARGET_FILE:nmd>
              --repo ${PROJECT_SOURCE_DIR} --data ${NMD_DEFAULT_DATA_DIR}
              --work ${CMAKE_CURRENT_BINARY_DIR}/signals)
    set_tests_properties("test_tools:SIGINT and SIGTERM stop train and transfer --pairs"
      PROPERTIES TIMEOUT 1200 LABELS slow)
  endif()
endif()

# `nmd transfer --pairs` on 2 threads with repeated styles (each encoded once):
# every output byte for byte the file of its pair transferred alone, and a
# failing pair still fails the command (pairs_test.py). Reads the shipped
# model and a few set-2 clips.
if(TARGET nmd)
  add_test(NAME "test_tools:nmd transfer --pairs writes the bytes of each pair alone"
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/pairs_test.py $<TARGET_FILE:nmd>
            ${PROJECT_SOURCE_DIR} ${NMD_DEFAULT_DATA_DIR} ${CMAKE_CURRENT_BINARY_DIR}/pairs)
endif()

# `nmd convert --rig` (io/retarget.hpp) checked with an independent BVH reader:
# a Bandai-Namco clip on a Mixamo-named rig in metres and back, within 0.1 cm.
# Debian's python3 (numpy), as the viewer's tests.
if(TARGET nmd)
  add_test(NAME "test_tools:nmd convert --rig round trip through a Mixamo rig in metres"
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/rig_test.py $<TARGET_FILE:nmd>
            ${NMD_DEFAULT_DATA_DIR} ${CMAKE_CURRENT_BINARY_DIR}/rig)
endif()

# The README's "Train on your own data" example run as written (a small model
# on the Xia clips through a labels file, then transfers, one with --rig);
# about 30 s of training on 2 threads, so not in the sanitizer build.
if(TARGET nmd AND NOT NMD_SANITIZE)
  add_test(NAME "test_tools:README example: train on your own data (Xia clips)"
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/own_data_test.py $<TARGET_FILE:nmd>
            ${PROJECT_SOURCE_DIR} ${NMD_DEFAULT_DATA_DIR} ${CMAKE_CURRENT_BINARY_DIR}/own_data)
endif()
