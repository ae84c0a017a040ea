#!/usr/bin/env bash
# Fresh Debian 12 to a finished default run: installs the packages, builds Kokkos
# (cached), builds Tremor (preset openmp) and runs inputs/quick.toml into runs/quick.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cmake --preset openmp
cmake --build --preset openmp -j "$(nproc)"
out=${1:-runs/quick}
# --overwrite: a second bootstrap replaces the first one's run (tremor refuses otherwise).
OMP_PROC_BIND=${OMP_PROC_BIND:-false} build/openmp/tremor run inputs/quick.toml --out "$out" --overwrite
