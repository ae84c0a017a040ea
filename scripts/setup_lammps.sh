#!/usr/bin/env bash
# Installs Debian's LAMMPS for the side-by-side benchmark (bench/vs_lammps/compare.py,
# docs/performance.md "Tremor vs LAMMPS"), and checks that it has what the comparison needs.
# scripts/setup.sh installs the package too, for the test that LAMMPS reads `tremor export`.
#
#   scripts/setup_lammps.sh     install the package if missing, then check what it offers
#
# Debian 12's `lammps` package (20220106.git7586adbb6a, i.e. LAMMPS 29 Sep 2021 update 2)
# installs the executable `lmp` (built with OpenMPI); the MPI launcher comes with it as
# `mpirun`. The checks below print the version and fail if the executable lacks the
# GRANULAR package (pair gran/hooke/history), which the comparison needs, and say whether
# the OPENMP package (`-sf omp`) is there.
set -euo pipefail

sudo=""; [ "$(id -u)" = 0 ] || sudo="sudo"

packages=(lammps)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup_lammps: installing ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

lmp=$(command -v lmp || true)
[ -n "$lmp" ] || { echo "setup_lammps: the lammps package installed no 'lmp' executable" >&2; exit 1; }
help=$("$lmp" -h)
version=$(printf '%s\n' "$help" | sed -nE 's/^Large-scale Atomic\/Molecular Massively Parallel Simulator - (.*)$/\1/p' | head -1)
echo "setup_lammps: $lmp, LAMMPS ${version:-(version not found in lmp -h)}"
# `lmp -h` lists the installed packages, and the styles by kind.
if printf '%s\n' "$help" | grep -qw "gran/hooke/history"; then
  echo "setup_lammps: GRANULAR present (pair gran/hooke/history)"
else
  echo "setup_lammps: this lmp has no pair gran/hooke/history (GRANULAR package missing)" >&2
  exit 1
fi
if printf '%s\n' "$help" | grep -qw "gran/hooke/history/omp"; then
  echo "setup_lammps: OPENMP present (pair gran/hooke/history/omp: run with -sf omp -pk omp N)"
else
  echo "setup_lammps: no OPENMP package: compare.py times the plain styles only"
fi
