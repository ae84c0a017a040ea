#!/usr/bin/env bash
# The whole test suite, from any state of the machine (installs what is missing first).
#   scripts/test.sh            Release build (preset openmp), every ctest test
#   scripts/test.sh debug      AddressSanitizer + UBSan build (preset debug)
set -euo pipefail
cd "$(dirname "$0")/.."
preset=${1:-openmp}
scripts/setup.sh
cmake --preset "$preset"
cmake --build --preset "$preset" -j "$(nproc)"
# Tests use one OpenMP thread each (TREMOR_TEST_THREADS) and run two at a time; the
# backend-agreement run uses two threads and runs alone.
export OMP_PROC_BIND=false
if [ "$preset" = debug ]; then
  # Under the sanitizers (about 25x slower) the portable kernels run on one thread only; their
  # two-thread registrations and the `long` comparison run in the release suite.
  ctest --preset "$preset" -j "$(nproc)" -E '[.]portable_2_threads$' -LE long
else
  ctest --preset "$preset" -j "$(nproc)"
fi
