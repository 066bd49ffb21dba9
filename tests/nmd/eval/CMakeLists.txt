# Tests of nmd::eval: the pair sampler, the metrics and the calibration rows on
# hand-made cases, the posture swap, classifier training on a small real subset,
# and `nmd eval` end to end on a tiny setting.
nmd_add_test(test_eval
  SOURCES pairs_test.cpp metrics_test.cpp protocol_test.cpp classifier_test.cpp grounding_test.cpp
    position_judge_test.cpp
    decisive_test.cpp probes_test.cpp
  LIBS nmd::eval nmd::plot)

# `nmd eval` from outside on the shipped model and classifiers: 6 pairs, 1 trial.
# It reads the whole of set 2 (cached) and transfers, so it is not run under the
# sanitizers.
if(TARGET nmd AND NOT NMD_SANITIZE)
  add_test(NAME "test_eval:nmd eval end to end"
    COMMAND ${CMAKE_COMMAND} -DNMD=$<TARGET_FILE:nmd> -DREPO=${PROJECT_SOURCE_DIR}
            -DDATA=${NMD_DEFAULT_DATA_DIR} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/eval_command_test
            -P ${CMAKE_CURRENT_SOURCE_DIR}/eval_command_test.cmake)
endif()
