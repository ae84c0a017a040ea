# Google Benchmark programs (Debian's libbenchmark-dev 1.7.1). Each has its own main()
# that initialises Kokkos; threads from OMP_NUM_THREADS or --kokkos-threads.
# How to run them and the numbers measured: docs/performance.md.
find_package(benchmark REQUIRED)
add_executable(bench_throughput bench_throughput.cpp)
target_link_libraries(bench_throughput PRIVATE tremor_core tremor_warnings benchmark::benchmark)
target_compile_definitions(bench_throughput PRIVATE TREMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Time-bounded mutation fuzzer of the scene-file loader, and with --runs of whole runs
# (docs/robustness.md, "Hostile input", "Fuzzing runs").
add_executable(fuzz_config fuzz_config.cpp)
target_link_libraries(fuzz_config PRIVATE tremor_core tremor_warnings CLI11::CLI11 hdf5::hdf5)

# Work-precision measurements of the time step (binary impacts, energy drift of an elastic
# gas), driven by bench/work_precision.py (docs/work_precision.md).
add_executable(bench_work_precision bench_work_precision.cpp)
target_link_libraries(bench_work_precision PRIVATE tremor_core tremor_warnings CLI11::CLI11)
