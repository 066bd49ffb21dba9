# Catch2 (v2) tests, one executable per source folder, registered with CTest
# test case by test case. Test cases tagged [slow] are skipped in sanitizer builds.
find_package(Catch2 REQUIRED)
include(Catch)

add_library(nmd_catch_main OBJECT catch_main.cpp)
target_link_libraries(nmd_catch_main PUBLIC Catch2::Catch2)

# Where tests find committed fixtures and the real data: $NMD_DATA at
# configure time, as tools/extract-data.sh and nmd read it, else
# ../shared/data beside the checkout.
set(NMD_FIXTURE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/fixtures)
if(DEFINED ENV{NMD_DATA} AND NOT "$ENV{NMD_DATA}" STREQUAL "")
  get_filename_component(NMD_DEFAULT_DATA_DIR "$ENV{NMD_DATA}" ABSOLUTE)
else()
  get_filename_component(NMD_DEFAULT_DATA_DIR ${PROJECT_SOURCE_DIR}/../shared/data ABSOLUTE)
endif()

function(nmd_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES} $<TARGET_OBJECTS:nmd_catch_main>)
  target_link_libraries(${name} PRIVATE Catch2::Catch2 ${ARG_LIBS} nmd::options)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE
    NMD_FIXTURE_DIR="${NMD_FIXTURE_DIR}" NMD_DEFAULT_DATA_DIR="${NMD_DEFAULT_DATA_DIR}")
  set(spec "")
  if(NMD_SANITIZE)
    set(spec "~[slow]")
  endif()
  # --warn NoTests: a test whose name CTest cannot pass back to Catch (a ";"
  # splits it) fails instead of matching nothing and passing.
  catch_discover_tests(${name} TEST_SPEC ${spec} TEST_PREFIX "${name}:" EXTRA_ARGS --warn NoTests
    PROPERTIES ENVIRONMENT "NMD_TEST_DATA=${NMD_DEFAULT_DATA_DIR}")
endfunction()

add_subdirectory(core)
add_subdirectory(autograd)
add_subdirectory(layers)
add_subdirectory(io)
add_subdirectory(nmd/infer)
add_subdirectory(nmd/model)
add_subdirectory(nmd/train)
add_subdirectory(nmd/transfer)
add_subdirectory(nmd/plot)
add_subdirectory(nmd/eval)
add_subdirectory(nmd/view)
add_subdirectory(tools)
if(NMD_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
