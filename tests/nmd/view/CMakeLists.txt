# Tests of nmd::view and `nmd view`: the page's escaping, labels, index and
# refusals in C++ (test_view, with a stand-in bundle), and the real pages in
# headless Chromium (browser_test.py, docs/viewer.md). The browser test skips
# (exit 77) only when chromium is not installed.
nmd_add_test(test_view SOURCES page_test.cpp LIBS nmd::view)

if(TARGET nmd)
  set(view_test ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.py)
  add_test(NAME "test_view:browser"
    COMMAND /usr/bin/python3 ${view_test} browser --nmd $<TARGET_FILE:nmd>
            --repo ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/browser)
  add_test(NAME "test_view:nmd view refuses a bad BVH"
    COMMAND /usr/bin/python3 ${view_test} refuse --nmd $<TARGET_FILE:nmd>
            --repo ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/refuse)
  set_tests_properties("test_view:browser" "test_view:nmd view refuses a bad BVH" PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 300 ENVIRONMENT "NMD_TEST_DATA=${NMD_DEFAULT_DATA_DIR}")
  # Two Chromium processes at once on two cores would only slow each other.
  set_tests_properties("test_view:browser" PROPERTIES RESOURCE_LOCK nmd_chromium)
endif()
