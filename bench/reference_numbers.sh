#!/usr/bin/env bash
# Re-measures the numbers of docs/performance.md that come from bench_throughput, /usr/bin/time,
# perf and `tremor batch`, and keeps each run's output as
#   OUT_DIR/<UTC date>-reference-<what>.json   (Google Benchmark JSON, or the batch timings)
#   OUT_DIR/<UTC date>-reference-<what>.txt    (/usr/bin/time -v, perf report)
# bench/reference_summary.py OUT_DIR then prints every number the docs quote from them.
#
#   bench/reference_numbers.sh [BUILD_DIR] [OUT_DIR]     (default build/openmp, bench/results of
#   this source tree; relative paths are relative to the current directory)
#
# About 6 minutes (at most 12) on the quiet 2-core machine of docs/performance.md (the
# 1e6-grain split about 80 s, `tremor batch` of 8 points 4 x 20 to 35 s, the rest short).
# 1-thread runs are pinned to CPU 0 (OMP_NUM_THREADS=1 taskset -c 0), 2-thread runs to
# CPUs 0 and 1. Needs the targets bench_throughput and tremor of BUILD_DIR, /usr/bin/time
# and perf.
#
# For a quick check of the script itself (not a measurement), environment variables shrink
# the runs: REFERENCE_BENCH_FLAGS (extra bench_throughput flags for every run, e.g.
# --steps=20), REFERENCE_LARGE_TILES (tiles of the 1e6 cell, default 28),
# REFERENCE_BATCH_STEPS (shear steps per `tremor batch` point, default 100000),
# REFERENCE_PROFILE_STEPS (steps of the profiled run, default 50000).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$(realpath -m "${1:-$root/build/openmp}")
out_dir=$(realpath -m "${2:-$root/bench/results}")
cd "$root"
bench=$build/bench/bench_throughput
tremor=$build/tremor
large_tiles=${REFERENCE_LARGE_TILES:-28}
batch_steps=${REFERENCE_BATCH_STEPS:-100000}
profile_steps=${REFERENCE_PROFILE_STEPS:-50000}
read -r -a extra <<<"${REFERENCE_BENCH_FLAGS:-}"
for exe in "$bench" "$tremor"; do
  [[ -x $exe ]] || { echo "reference_numbers.sh: $exe not found: build bench_throughput and tremor first" >&2; exit 2; }
done
for tool in /usr/bin/time perf taskset; do
  command -v "$tool" >/dev/null || { echo "reference_numbers.sh: $tool not found" >&2; exit 2; }
done
mkdir -p "$out_dir"
stamp=$(date -u +%Y-%m-%d)
prefix=$out_dir/$stamp-reference
work=$(mktemp -d /tmp/tremor_reference.XXXXXX)
trap 'rm -rf "$work"' EXIT
export OMP_PROC_BIND=false
cache=$work/packing.bin   # the paper packing, prepared by the first run, read by the others
started=$SECONDS

# bench_at THREADS CPUS WHAT [flags...]: one bench_throughput run into $prefix-WHAT.json.
bench_at() {
  local threads=$1 cpus=$2 what=$3
  shift 3
  echo "== $what: OMP_NUM_THREADS=$threads taskset -c $cpus bench_throughput $*" >&2
  OMP_NUM_THREADS=$threads taskset -c "$cpus" "$bench" --packing-cache="$cache" "$@" "${extra[@]}" \
    --benchmark_out="$prefix-$what.json" --benchmark_out_format=json >"$work/$what.stdout"
  echo "wrote $prefix-$what.json" >&2
}

# Time per step and per stage, and per listed pair against N (split/ at 1300, 11700, 1.3e5,
# 1e6 grains), and one neighbour rebuild (rebuild/).
bench_at 1 0 split-t1 \
  --benchmark_filter='^(split/(paper_novib_sorted|paper_gamma10_sorted|tiled_10x10_sorted)|rebuild/(paper_novib_sorted|tiled_10x10_sorted))/'
bench_at 1 0 split-tiles3-t1 --tiles=3 --benchmark_filter='^split/tiled_3x3_sorted/'
bench_at 1 0 "split-tiles$large_tiles-t1" --tiles="$large_tiles" \
  --benchmark_filter="^split/tiled_${large_tiles}x${large_tiles}_sorted/"

# One launch of an empty kernel: OpenMP, Serial, the step's launch; 1 and 2 threads.
bench_at 1 0 launch-t1 --benchmark_filter='^launch/'
bench_at 2 0,1 launch-t2 --benchmark_filter='^launch/'

# 2 threads over 1 against N: the paper cell and the cell tiled 2 x 2, 3 x 3, 5 x 5, 10 x 10.
for threads in 1 2; do
  cpus=0
  [[ $threads == 2 ]] && cpus=0,1
  bench_at "$threads" "$cpus" "threads-t$threads" --benchmark_filter='^shear/(paper_novib_sorted|tiled_10x10_sorted)/'
  for tiles in 2 3 5; do
    bench_at "$threads" "$cpus" "threads-tiles$tiles-t$threads" --tiles=$tiles \
      --benchmark_filter="^shear/tiled_${tiles}x${tiles}_sorted/"
  done
done

# Host batch (SimulationBatch) and one-State Ensemble of 16 paper systems, 4000 steps:
# on 2 threads, against two 1-thread processes at once (one per CPU), and on 1 thread.
batch_filter='^(batch|ensemble)/(novib|gamma10)/(1|16)/'
bench_at 1 0 batch-t1 --steps=4000 --benchmark_filter="$batch_filter"
bench_at 2 0,1 batch-t2 --steps=4000 --benchmark_filter='^(batch|ensemble)/(novib|gamma10)/16/'
bench_at 1 0 batch-cpu0 --steps=4000 --benchmark_filter='^batch/(novib|gamma10)/16/' &
first=$!
bench_at 1 1 batch-cpu1 --steps=4000 --benchmark_filter='^batch/(novib|gamma10)/16/' &
second=$!
wait $first
wait $second

# The frictionless variant against the general kernels (its own preparation, mu_g = 0).
cache_main=$cache
cache=$work/packing-frictionless.bin
bench_at 1 0 frictionless-t1 --set=contact.friction=0 --benchmark_filter='^shear/paper_(novib|gamma10)(_general)?/'

# neighbor.near_skin (default 0.01 d): the sorted paper cells and the tiled 10 x 10 cell.
for near in 0.005 0.01 0.02 0.03; do
  cache=$work/packing-near-$near.bin
  bench_at 1 0 "near-skin-$near-t1" --set=neighbor.near_skin=$near \
    --benchmark_filter='^shear/(paper_novib_sorted|paper_gamma10_sorted|tiled_10x10_sorted)/'
done
cache=$cache_main

# Peak resident size at N = 1e6 (tiled 28 x 28) against N = 1300, 1 thread, 20 steps.
memory() {  # memory WHAT [flags...]
  local what=$1
  shift
  echo "== memory-$what: /usr/bin/time -v bench_throughput --steps=20 $*" >&2
  OMP_NUM_THREADS=1 taskset -c 0 /usr/bin/time -v -o "$prefix-memory-$what.txt" "$bench" --packing-cache="$cache" \
    --steps=20 "$@" --benchmark_out="$prefix-memory-$what.json" --benchmark_out_format=json >"$work/memory-$what.stdout"
  echo "wrote $prefix-memory-$what.txt and .json" >&2
}
memory "tiles$large_tiles" --tiles="$large_tiles" --benchmark_filter="^shear/tiled_${large_tiles}x${large_tiles}/"
memory paper --benchmark_filter='^shear/paper_novib/'

# Where the time of a step goes: timer samples of shear/paper_novib_sorted, 1 thread.
echo "== profile: perf record -e cpu-clock bench_throughput --steps=$profile_steps" >&2
OMP_NUM_THREADS=1 taskset -c 0 perf record -q -e cpu-clock -F 4000 -o "$work/perf.data" -- "$bench" \
  --packing-cache="$cache" --steps="$profile_steps" --benchmark_filter='^shear/paper_novib_sorted/' \
  >"$work/profile.stdout" 2>"$work/profile.stderr"
{
  echo "# perf record -e cpu-clock -F 4000 of OMP_NUM_THREADS=1 taskset -c 0 bench_throughput"
  echo "#   --steps=$profile_steps --benchmark_filter='^shear/paper_novib_sorted/'"
  perf report -i "$work/perf.data" --stdio --no-children --sort symbol --percent-limit 0.5 2>/dev/null
} >"$prefix-profile.txt"
echo "wrote $prefix-profile.txt" >&2

# `tremor batch` of 8 paper points (one packing, I = 1.25e-3 to 3e-3, $batch_steps shear
# steps each, 2 threads in all) against `tremor run` two at a time.
echo "== batch-runs: 8 points of $batch_steps steps" >&2
OMP_NUM_THREADS=1 "$bench" --packing-cache="$cache" --tiles=1 --write-packing="$work/packing.h5" 2>"$work/write.stderr"
grains=$(sed -n 's/.*L = [0-9.e+]*, \([0-9]*\) grains).*/\1/p' "$work/write.stderr")
[[ -n $grains ]] || { echo "reference_numbers.sh: no grain count in $work/write.stderr" >&2; exit 1; }
scenes=()
for k in 1 2 3 4 5 6 7 8; do
  inertial=$(awk -v k=$k 'BEGIN { printf "%.5g", 1e-3 + 0.25e-3 * k }')
  "$tremor" check inputs/paper_novib.toml --set prepare.mode=file --set prepare.packing="$work/packing.h5" \
    --set time.steps="$batch_steps" --set drive.inertial_number="$inertial" >"$work/p$k.toml"
  scenes+=("$work/p$k.toml")
done
now() { date +%s.%N; }
lone_pairs() {  # tremor run, two at a time, one per CPU, into $work/$1; $2...: extra flags
  local dir=$1 k first second
  shift
  for k in 1 3 5 7; do
    OMP_NUM_THREADS=1 taskset -c 0 "$tremor" run "$work/p$k.toml" "$@" --out "$work/$dir/p$k" --threads 1 --quiet &
    first=$!
    OMP_NUM_THREADS=1 taskset -c 1 "$tremor" run "$work/p$((k + 1)).toml" "$@" --out "$work/$dir/p$((k + 1))" \
      --threads 1 --quiet &
    second=$!
    wait $first
    wait $second
  done
}
t0=$(now); lone_pairs lone; t_lone=$(awk -v a="$t0" -v b="$(now)" 'BEGIN { print b - a }')
t0=$(now); lone_pairs lone-nosort --set neighbor.sort_every=0
t_lone_nosort=$(awk -v a="$t0" -v b="$(now)" 'BEGIN { print b - a }')
t0=$(now)
taskset -c 0,1 "$tremor" batch "${scenes[@]}" --out "$work/host" --layout host --threads 2 --quiet
t_host=$(awk -v a="$t0" -v b="$(now)" 'BEGIN { print b - a }')
t0=$(now)
taskset -c 0,1 "$tremor" batch "${scenes[@]}" --set neighbor.sort_every=0 --out "$work/ensemble" --layout ensemble \
  --threads 2 --quiet
t_ensemble=$(awk -v a="$t0" -v b="$(now)" 'BEGIN { print b - a }')
cat >"$prefix-batch-runs.json" <<EOF
{
  "format": "tremor-reference-batch-runs",
  "date": "$(date -u +%Y-%m-%dT%H:%M:%SZ)",
  "host": "$(hostname -s)",
  "tremor_version": "$("$tremor" --version 2>&1 | head -n 1)",
  "points": 8,
  "inertial_numbers": [0.00125, 0.0015, 0.00175, 0.002, 0.00225, 0.0025, 0.00275, 0.003],
  "shear_steps_per_point": $batch_steps,
  "grains_per_point": $grains,
  "wall_seconds": {
    "tremor run, two at a time, 1 thread each (taskset -c 0 and -c 1)": $t_lone,
    "tremor run with neighbor.sort_every=0, two at a time": $t_lone_nosort,
    "tremor batch --layout host --threads 2": $t_host,
    "tremor batch --layout ensemble --threads 2 --set neighbor.sort_every=0": $t_ensemble
  }
}
EOF
echo "wrote $prefix-batch-runs.json" >&2
echo "reference_numbers.sh: done in $((SECONDS - started)) s; bench/reference_summary.py $out_dir --date $stamp" >&2
