# libFuzzer targets (clang only): cmake -DCMAKE_CXX_COMPILER=clang++ -DNMD_BUILD_FUZZERS=ON,
# then run e.g. build/<dir>/tests/fuzz/fuzz_safetensors tests/fuzz/corpus/safetensors -max_total_time=300.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "NMD_BUILD_FUZZERS needs clang (libFuzzer); configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

function(nmd_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} nmd::options)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer -g)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endfunction()

# The header-only reader core needs no library; nmd::io brings its include path.
nmd_add_fuzzer(fuzz_safetensors SOURCES fuzz_safetensors.cpp LIBS nmd::io)
