# nmd_bench_infer: latency of the inference library (docs/embedding.md);
# torch_infer.py runs it next to PyTorch's forward of the same model.
add_executable(nmd_bench_infer bench_infer.cpp)
target_link_libraries(nmd_bench_infer PRIVATE nmd::infer cxxopts::cxxopts nmd::options)
target_compile_definitions(nmd_bench_infer PRIVATE NMD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
