# Benchmarks. nmd_bench_kernels times the LSTM / GRU kernels and one NMD training
# iteration (docs/benchmarks.md); torch_kernels.py runs it next to PyTorch.
find_package(Threads REQUIRED)
add_executable(nmd_bench_kernels bench_kernels.cpp)
target_link_libraries(nmd_bench_kernels PRIVATE nmd::layers nmd::model cxxopts::cxxopts
                      Threads::Threads nmd::options)

# The inference library's latency benchmark (docs/embedding.md).
add_subdirectory(infer)
