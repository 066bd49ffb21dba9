# libFuzzer targets (clang only): cmake -DCMAKE_CXX_COMPILER=clang++ -DNMD_BUILD_FUZZERS=ON,
# then run e.g. build/<dir>/tests/fuzz/fuzz_safetensors tests/fuzz/corpus/safetensors -max_total_time=300.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "NMD_BUILD_FUZZERS needs clang (libFuzzer); configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

function(nmd_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} nmd::options)
  # -fno-sanitize-recover: undefined behaviour stops the run and leaves a crash
  # file (it only printed a line, and fuzz_transfer's first finding left none).
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined
                         -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endfunction()

# The header-only reader core needs no library; nmd::io brings its include path.
nmd_add_fuzzer(fuzz_safetensors SOURCES fuzz_safetensors.cpp LIBS nmd::io)

# The BVH reader lives in nmd_io: instrument the library too, or libFuzzer
# would see no coverage inside the parser (use a build folder of its own).
target_compile_options(nmd_io PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                       -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
target_link_options(nmd_io INTERFACE -fsanitize=address,undefined)
nmd_add_fuzzer(fuzz_bvh SOURCES fuzz_bvh.cpp LIBS nmd::io)

# The three targets over checkpoints, the pairs CSV and the transfer path: the
# pairs parser, the model-data reader and the Stylizer are instrumented too.
# They link no training code (tiny_model.hpp writes its checkpoint with io),
# which keeps this build to the inference side.
target_compile_options(nmd_transfer PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                       -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
target_link_options(nmd_transfer INTERFACE -fsanitize=address,undefined)
nmd_add_fuzzer(fuzz_checkpoint_metadata SOURCES fuzz_checkpoint_metadata.cpp LIBS nmd::transfer)
nmd_add_fuzzer(fuzz_pairs_csv SOURCES fuzz_pairs_csv.cpp LIBS nmd::transfer)
nmd_add_fuzzer(fuzz_transfer SOURCES fuzz_transfer.cpp LIBS nmd::transfer)
