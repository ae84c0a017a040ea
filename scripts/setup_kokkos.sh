#!/usr/bin/env bash
# Builds a newer Kokkos than scripts/setup.sh's 3.4.1 (OpenMP) into a cached prefix outside
# the source tree: the CUDA build needs Kokkos >= 4.7.1 (CUDA 13). scripts/setup.sh stays the
# default setup; docs/gpu.md says how to build Tremor against what this installs.
#
#   scripts/setup_kokkos.sh --cuda [--arch HOPPER90] Kokkos CUDA + OpenMP + Serial
#                                                    -> $TREMOR_DEPS/kokkos-VERSION-cuda
#   scripts/setup_kokkos.sh --openmp                 Kokkos OpenMP + Serial
#                                                    -> $TREMOR_DEPS/kokkos-VERSION-openmp
#   scripts/setup_kokkos.sh --source-only DIR        copy the unpacked source to DIR (e.g.
#                                                    a git-ignored folder that travels with
#                                                    the repository to a GPU machine)
#   --source PATH  use this Kokkos instead of downloading: an unpacked release or a git
#                  checkout (a folder with CMakeLists.txt), or a release tarball (.tar.gz)
#   --jobs N       build parallelism (default: nproc)
#   TREMOR_DEPS    cache root (default ~/.cache/tremor)
#
# Without --source it downloads the pinned release below and checks its SHA-256. Everything
# is built with CMAKE_CXX_STANDARD=20 (Kokkos 5 requires it), so configure Tremor with
# -DCMAKE_CXX_STANDARD=20 against these installs (the cuda preset does).
set -euo pipefail

version=4.7.01
url="https://github.com/kokkos/kokkos/releases/download/$version/kokkos-$version.tar.gz"
sha256=404cf33e76159e83b8b4ad5d86f6899d442b5da4624820ab457412116cdcd201
deps=${TREMOR_DEPS:-${XDG_CACHE_HOME:-$HOME/.cache}/tremor}
mode="" arch="HOPPER90" copy_to="" source_path="" jobs=$(nproc)
usage() { sed -n '2,21p' "$0" | sed 's/^# \{0,1\}//'; exit "${1:-0}"; }
while [ $# -gt 0 ]; do
  case "$1" in
    --openmp) mode=openmp ;;
    --cuda) mode=cuda ;;
    --arch) arch=${2:?--arch needs a Kokkos architecture name, e.g. HOPPER90}; shift ;;
    --source-only) mode=source; copy_to=${2:?--source-only needs a folder}; shift ;;
    --source) source_path=${2:?--source needs a folder or a tarball}; shift ;;
    --jobs) jobs=${2:?--jobs needs a number}; shift ;;
    -h|--help) usage 0 ;;
    *) echo "setup_kokkos: unknown option '$1'" >&2; usage 1 >&2 ;;
  esac
  shift
done
[ -n "$mode" ] || { echo "setup_kokkos: give --openmp, --cuda or --source-only DIR" >&2; exit 1; }

# The source tree of a release tarball, unpacked under $deps/src.
unpack() {
  local tarball=$1 dest
  dest="$deps/src/$(basename "$tarball" | sed -E 's/\.tar\.(gz|bz2|xz)$|\.tgz$//')"
  if [ ! -f "$dest/CMakeLists.txt" ]; then
    rm -rf "$dest"; mkdir -p "$dest"
    tar -xf "$tarball" -C "$dest" --strip-components=1 ||
      { echo "setup_kokkos: cannot unpack $tarball" >&2; exit 1; }
  fi
  echo "$dest"
}

fetch_source() {
  local tarball="$deps/src/kokkos-$version.tar.gz"
  mkdir -p "$deps/src"
  if [ ! -f "$tarball" ]; then
    local ok=0
    if command -v curl > /dev/null; then
      curl -fsSL --retry 2 -o "$tarball.part" "$url" && ok=1
    elif command -v wget > /dev/null; then
      wget -q -O "$tarball.part" "$url" && ok=1
    fi
    if [ $ok != 1 ]; then
      rm -f "$tarball.part"
      cat >&2 <<EOT
setup_kokkos: could not download $url
  Download kokkos-$version.tar.gz (SHA-256 $sha256) on a machine with network and either
  put it at $tarball and run this again, or pass it (or its unpacked folder, or a Kokkos
  git checkout of version >= 4.7.1) with --source PATH.
EOT
      exit 1
    fi
    mv "$tarball.part" "$tarball"
  fi
  local got
  got=$(sha256sum "$tarball" | cut -d' ' -f1)
  if [ "$got" != "$sha256" ]; then
    echo "setup_kokkos: $tarball has SHA-256 $got, expected $sha256 (Kokkos $version); remove it and retry" >&2
    exit 1
  fi
  unpack "$tarball"
}

if [ -n "$source_path" ]; then
  if [ -f "$source_path" ]; then
    src=$(unpack "$(cd "$(dirname "$source_path")" && pwd)/$(basename "$source_path")")
  elif [ -f "$source_path/CMakeLists.txt" ]; then
    src=$(cd "$source_path" && pwd)
  else
    echo "setup_kokkos: --source $source_path is neither a Kokkos source folder nor a tarball" >&2
    exit 1
  fi
else
  src=$(fetch_source)
fi
# The version is set in CMakeLists.txt (up to 4.x) or in cmake/kokkos_version.cmake (5.x).
found=$({ cat "$src/CMakeLists.txt" "$src/cmake/kokkos_version.cmake" 2>/dev/null || true; } |
        sed -nE 's/.*set\(Kokkos_VERSION_(MAJOR|MINOR|PATCH) ([0-9]+)\).*/\2/p' | paste -sd. | cut -d. -f1-3)
[ -n "$found" ] || { echo "setup_kokkos: no Kokkos version found in $src" >&2; exit 1; }
major=${found%%.*} rest=${found#*.}
minor=${rest%%.*}
if [ "$major" -lt 4 ] || { [ "$major" = 4 ] && [ "$minor" -lt 7 ]; }; then
  echo "setup_kokkos: Kokkos $found at $src is older than 4.7.1, which CUDA 13 needs" >&2
  [ "$mode" = cuda ] && exit 1
fi
echo "setup_kokkos: Kokkos source $found at $src"

if [ "$mode" = source ]; then
  mkdir -p "$copy_to"
  # Only what a build needs: the tests, examples, benchmarks and docs are most of the size.
  tar -C "$src" --exclude=./core/unit_test --exclude=./containers/unit_tests \
      --exclude=./algorithms/unit_tests --exclude=./simd/unit_tests --exclude=./example \
      --exclude=./benchmarks --exclude=./docs --exclude=./.git -cf - . | tar -C "$copy_to" -xf -
  echo "setup_kokkos: source copied to $copy_to ($(du -sh "$copy_to" | cut -f1))"
  exit 0
fi

backends=(-DKokkos_ENABLE_SERIAL=ON -DKokkos_ENABLE_OPENMP=ON)
compiler=()
# A 4.x source is built without its code deprecated in 4, which is what 5.0 removed, so a
# Tremor build against it shows the same API breaks a 5.x build would.
[ "${found%%.*}" = 4 ] && backends+=(-DKokkos_ENABLE_DEPRECATED_CODE_4=OFF)
if [ "$mode" = cuda ]; then
  prefix="$deps/kokkos-$found-cuda"
  # No relaxed constexpr: Tremor's kernels must not call host-only constexpr functions.
  backends+=(-DKokkos_ENABLE_CUDA=ON "-DKokkos_ARCH_${arch}=ON")
  nvcc=$(command -v nvcc || echo /usr/local/cuda/bin/nvcc)
  [ -x "$nvcc" ] || { echo "setup_kokkos: --cuda needs nvcc on PATH or in /usr/local/cuda/bin" >&2; exit 1; }
  export PATH="$(dirname "$nvcc"):$PATH"
  # nvcc_wrapper compiles for its built-in default architecture until Kokkos adds its own
  # flags, so CMake's compiler check fails where nvcc dropped that default (CUDA 13 has no
  # sm_70). Use a copy whose default is the chosen architecture, here and in the install.
  sm="sm_${arch//[!0-9]/}"
  mkdir -p "$deps/src/nvcc_wrapper-$sm"
  sed -E "s/^default_arch=\"sm_[0-9]+\"/default_arch=\"$sm\"/" "$src/bin/nvcc_wrapper" \
    > "$deps/src/nvcc_wrapper-$sm/nvcc_wrapper"
  chmod +x "$deps/src/nvcc_wrapper-$sm/nvcc_wrapper"
  compiler=(-DCMAKE_CXX_COMPILER="$deps/src/nvcc_wrapper-$sm/nvcc_wrapper")
else
  prefix="$deps/kokkos-$found-openmp"
fi
if [ -f "$prefix/lib/cmake/Kokkos/KokkosConfig.cmake" ] ||
   [ -f "$prefix/lib64/cmake/Kokkos/KokkosConfig.cmake" ]; then
  echo "setup_kokkos: Kokkos cached at $prefix"
  exit 0
fi
build="$deps/src/kokkos-$found-build-$mode"
rm -rf "$build"
cmake -S "$src" -B "$build" -G Ninja \
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX="$prefix" \
  -DCMAKE_CXX_STANDARD=20 -DCMAKE_POSITION_INDEPENDENT_CODE=ON \
  -DKokkos_ENABLE_TESTS=OFF -DKokkos_ENABLE_EXAMPLES=OFF "${compiler[@]}" "${backends[@]}"
cmake --build "$build" -j "$jobs"
cmake --install "$build"
[ "$mode" = cuda ] && cp "$deps/src/nvcc_wrapper-$sm/nvcc_wrapper" "$prefix/bin/nvcc_wrapper"
rm -rf "$build"
echo "setup_kokkos: Kokkos $found ($mode) installed at $prefix"
