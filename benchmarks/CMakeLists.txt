# Benchmarks (added with the kernels).
