# Tests of the nmd program from outside: hostile inputs and outputs refused
# with the right exit code and message.
if(TARGET nmd)
  add_test(NAME "test_tools:hostile inputs and outputs are refused"
    COMMAND ${CMAKE_COMMAND} -DNMD=$<TARGET_FILE:nmd> -DREPO=${PROJECT_SOURCE_DIR}
            -DDATA=${NMD_DEFAULT_DATA_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/hostile
            -P ${CMAKE_CURRENT_SOURCE_DIR}/hostile_test.cmake)
endif()
