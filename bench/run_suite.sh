#!/usr/bin/env bash
# Runs the throughput benchmark at 1 and 2 threads and keeps Google Benchmark's JSON of each
# run in bench/results/<date>-<host>-t<threads>[-tiles<n>].json, for bench/compare_results.py.
#   bench/run_suite.sh [BUILD_DIR] [extra bench_throughput flags...]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/openmp}
shift || true
stamp=$(date -u +%Y%m%dT%H%M%SZ)-$(hostname -s)
mkdir -p bench/results
# Every case at the default tiling (the paper cell, N = 1300, and the tiled cell of 1.3e5
# grains), then the tiled cell alone at about 1e4 (3 x 3 tiles, N = 11700) and 1e6 grains
# (28 x 28, N = 1019200; about 0.5 GB, a few minutes per thread count).
for threads in 1 2; do
  out=bench/results/${stamp}-t${threads}.json
  OMP_PROC_BIND=false OMP_NUM_THREADS=$threads "$build/bench/bench_throughput" \
    --packing-cache=/tmp/tremor_bench_packing.bin --benchmark_out="$out" --benchmark_out_format=json "$@"
  echo "wrote $out"
  for tiles in 3 28; do
    out=bench/results/${stamp}-t${threads}-tiles${tiles}.json
    OMP_PROC_BIND=false OMP_NUM_THREADS=$threads "$build/bench/bench_throughput" \
      --packing-cache=/tmp/tremor_bench_packing.bin --tiles=$tiles \
      --benchmark_filter="^(shear|split|rebuild)/tiled_${tiles}x${tiles}" \
      --benchmark_out="$out" --benchmark_out_format=json "$@"
    echo "wrote $out"
  done
done
