#!/usr/bin/env bash
# Installs everything Tremor needs on a fresh Debian 12 machine and builds Kokkos
# (OpenMP + Serial) into a cached prefix outside the source tree.
#
#   scripts/setup.sh            install packages, build Kokkos if not cached
#   KOKKOS_ROOT=/my/kokkos ...  skip the Kokkos build and use this one
#   TREMOR_DEPS=/path ...       where the cached Kokkos lives (default ~/.cache/tremor)
set -euo pipefail

deps=${TREMOR_DEPS:-${XDG_CACHE_HOME:-$HOME/.cache}/tremor}
kokkos_prefix="$deps/kokkos-3.4.1-openmp"
sudo=""; [ "$(id -u)" = 0 ] || sudo="sudo"

# The last two lines are for the tests of the ecosystem (tests/ecosystem): readers of
# `tremor export` (ASE, LAMMPS), tremor_io's pytest and pip install, and a one-node Slurm.
packages=(build-essential cmake ninja-build pkg-config dpkg-dev xz-utils
          libeigen3-dev libhdf5-dev hdf5-tools libssl-dev libtomlplusplus-dev libcli11-dev libfmt-dev
          libgtest-dev libgmock-dev libbenchmark-dev
          python3 python3-numpy python3-h5py python3-matplotlib
          python3-pytest python3-ase lammps python3-pip python3-venv python3-setuptools python3-wheel
          slurm-wlm munge clang-format-14)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

if [ -n "${KOKKOS_ROOT:-${Kokkos_ROOT:-}}" ]; then
  echo "setup: using the Kokkos at ${KOKKOS_ROOT:-$Kokkos_ROOT}"
  exit 0
fi
if [ -f "$kokkos_prefix/lib/cmake/Kokkos/KokkosConfig.cmake" ] ||
   [ -f "$kokkos_prefix/lib64/cmake/Kokkos/KokkosConfig.cmake" ]; then
  echo "setup: Kokkos cached at $kokkos_prefix"
  exit 0
fi

# Debian's libtrilinos-kokkos-dev is Serial-only; its trilinos source package carries a
# standalone Kokkos 3.4.1 in packages/kokkos. Fetch the source through a private apt
# configuration whose source list is the machine's own, with the type changed to deb-src.
work="$deps/src"
apt_dir="$deps/apt"
mkdir -p "$work" "$apt_dir/lists/partial" "$apt_dir/sources.list.d"
rm -f "$apt_dir"/sources.list.d/*
found=0
for f in /etc/apt/sources.list.d/*.sources; do
  [ -f "$f" ] || continue
  sed -E 's/^Types:.*/Types: deb-src/' "$f" > "$apt_dir/sources.list.d/$(basename "$f")"; found=1
done
for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list; do
  [ -f "$f" ] || continue
  sed -nE 's/^deb[[:space:]]/deb-src /p' "$f" > "$apt_dir/sources.list.d/$(basename "$f")"; found=1
done
[ $found = 1 ] || { echo "setup: no apt source entry to copy" >&2; exit 1; }
apt_opts=(-o "Dir::Etc::SourceList=/dev/null" -o "Dir::Etc::SourceParts=$apt_dir/sources.list.d"
          -o "Dir::State::Lists=$apt_dir/lists" -o "Dir::Cache=$apt_dir/cache")
mkdir -p "$apt_dir/cache/archives/partial"
apt-get "${apt_opts[@]}" update -qq
(cd "$work" && apt-get "${apt_opts[@]}" source --download-only trilinos)
orig=$(ls "$work"/trilinos_*.orig.tar.* | head -1)
echo "setup: unpacking packages/kokkos from $(basename "$orig")"
rm -rf "$work/kokkos-src"
mkdir -p "$work/kokkos-src"
tar -xf "$orig" -C "$work/kokkos-src" --wildcards '*/packages/kokkos/*' --strip-components=3
version=$(sed -nE 's/.*set\(Kokkos_VERSION_(MAJOR|MINOR|PATCH) ([0-9]+)\).*/\2/p' "$work/kokkos-src/CMakeLists.txt" | paste -sd.)
echo "setup: Kokkos source version $version"

cmake -S "$work/kokkos-src" -B "$work/kokkos-build" -G Ninja \
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX="$kokkos_prefix" \
  -DCMAKE_CXX_STANDARD=17 -DCMAKE_POSITION_INDEPENDENT_CODE=ON \
  -DKokkos_ENABLE_SERIAL=ON -DKokkos_ENABLE_OPENMP=ON -DKokkos_ENABLE_TESTS=OFF
cmake --build "$work/kokkos-build" -j "$(nproc)"
cmake --install "$work/kokkos-build"
rm -rf "$work/kokkos-build"
echo "setup: Kokkos installed at $kokkos_prefix"
