#!/usr/bin/env bash
# Runs the throughput benchmark at 1 and 2 threads and keeps Google Benchmark's JSON of each
# run in bench/results/<date>-<host>-t<threads>.json, for bench/compare_results.py.
#   bench/run_suite.sh [BUILD_DIR] [extra bench_throughput flags...]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/openmp}
shift || true
stamp=$(date -u +%Y%m%dT%H%M%SZ)-$(hostname -s)
mkdir -p bench/results
for threads in 1 2; do
  out=bench/results/${stamp}-t${threads}.json
  OMP_PROC_BIND=false OMP_NUM_THREADS=$threads "$build/bench/bench_throughput" \
    --packing-cache=/tmp/tremor_bench_packing.bin --benchmark_out="$out" --benchmark_out_format=json "$@"
  echo "wrote $out"
done
