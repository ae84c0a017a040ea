#!/bin/bash
# Tremor (host kernels) against LAMMPS, 1 core, both pinned to CPU 0, at N = 1300 (no
# vibration, and Gamma = 10, A~ = 0.1 from the same packing), 1.3e5 (the paper packing tiled
# 10 x 10) and 1.02e6 (28 x 28, fewer steps). About 9 minutes on a quiet machine.
#   bench/vs_lammps/large_cells.sh [BUILD_DIR] [OUT_DIR]   (default build/openmp, a fresh /tmp dir)
# Writes OUT_DIR/vs_lammps_{1300_novib,1300_gamma10,130k,1m}.json and .txt (compare.py's table).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build=$(realpath -m "${1:-$root/build/openmp}")
out=$(realpath -m "${2:-$(mktemp -d /tmp/tremor_large_cells.XXXXXX)}")
mkdir -p "$out"
export OMP_PROC_BIND=false OMP_WAIT_POLICY=passive
bench=$build/bench/bench_throughput
cd "$root"
cmp() { /usr/bin/python3 bench/vs_lammps/compare.py --tremor "$build/tremor" --threads 1 --cpus 0 --no-replica --wait-idle 5 "$@"; }
cmp --steps 100000 --repeats 3 --work "$out/w1300" --out "$out/vs_lammps_1300_novib.json" > "$out/1300_novib.txt" 2>&1
cmp --steps 100000 --repeats 3 --packing "$out/w1300/prepare/packing.h5" --set drive.gamma=10 --set drive.amplitude=0.1 \
    --work "$out/w1300g" --out "$out/vs_lammps_1300_gamma10.json" > "$out/1300_gamma10.txt" 2>&1
OMP_NUM_THREADS=1 taskset -c 0 "$bench" --tiles=10 --write-packing="$out/tiled10.h5" > "$out/write10.txt" 2>&1
cmp --steps 2000 --thermo-every 2000 --repeats 2 --packing "$out/tiled10.h5" --set cell.L=100 --set grains.count=110000 \
    --work "$out/w10" --out "$out/vs_lammps_130k.json" > "$out/130k.txt" 2>&1
OMP_NUM_THREADS=1 taskset -c 0 "$bench" --tiles=28 --write-packing="$out/tiled28.h5" > "$out/write28.txt" 2>&1
cmp --steps 300 --thermo-every 300 --repeats 2 --packing "$out/tiled28.h5" --set cell.L=280 --set grains.count=862400 \
    --work "$out/w28" --out "$out/vs_lammps_1m.json" > "$out/1m.txt" 2>&1
rm -rf "$out/w1300g" "$out/w10" "$out/w28" "$out/tiled28.h5"
grep -h "Tremor/LAMMPS per core" "$out"/{1300_novib,1300_gamma10,130k,1m}.txt
echo "large_cells.sh: results in $out"
