#!/usr/bin/env bash
# Fetches the Kokkos 5.2.2 source (Debian's `kokkos` source package, suite sid) and builds
# it into a cached prefix outside the source tree. scripts/setup.sh stays the default setup
# (Kokkos 3.4.1 OpenMP); this script gives the newer Kokkos the CUDA build needs.
#
#   scripts/setup_kokkos.sh --openmp                 Kokkos 5.2.2 OpenMP + Serial
#                                                    -> $TREMOR_DEPS/kokkos-5.2.2-openmp
#   scripts/setup_kokkos.sh --cuda [--arch HOPPER90] Kokkos 5.2.2 CUDA + OpenMP + Serial
#                                                    -> $TREMOR_DEPS/kokkos-5.2.2-cuda
#   scripts/setup_kokkos.sh --source-only DIR        copy the unpacked source to DIR (e.g.
#                                                    a git-ignored folder that travels with
#                                                    the repository to a GPU machine)
#   --source DIR   use this unpacked Kokkos source instead of fetching (offline machines)
#   --jobs N       build parallelism (default: nproc)
#   TREMOR_DEPS    cache root (default ~/.cache/tremor)
#
# Kokkos 5 requires C++20, so everything here is built with CMAKE_CXX_STANDARD=20 and
# Tremor must be configured with -DCMAKE_CXX_STANDARD=20 against these installs.
set -euo pipefail

version=5.2.2
deps=${TREMOR_DEPS:-${XDG_CACHE_HOME:-$HOME/.cache}/tremor}
mode="" arch="HOPPER90" copy_to="" source_dir="" jobs=$(nproc)
usage() { sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit "${1:-0}"; }
while [ $# -gt 0 ]; do
  case "$1" in
    --openmp) mode=openmp ;;
    --cuda) mode=cuda ;;
    --arch) arch=${2:?--arch needs a Kokkos architecture name, e.g. HOPPER90}; shift ;;
    --source-only) mode=source; copy_to=${2:?--source-only needs a folder}; shift ;;
    --source) source_dir=${2:?--source needs a folder}; shift ;;
    --jobs) jobs=${2:?--jobs needs a number}; shift ;;
    -h|--help) usage 0 ;;
    *) echo "setup_kokkos: unknown option '$1'" >&2; usage 1 >&2 ;;
  esac
  shift
done
[ -n "$mode" ] || { echo "setup_kokkos: give --openmp, --cuda or --source-only DIR" >&2; exit 1; }

fetch_source() {
  local work="$deps/src" apt_dir="$deps/apt-sid"
  local src="$work/kokkos-$version"
  if [ -f "$src/CMakeLists.txt" ]; then echo "$src"; return; fi
  mkdir -p "$work" "$apt_dir/lists/partial" "$apt_dir/sources.list.d" "$apt_dir/cache/archives/partial"
  rm -f "$apt_dir"/sources.list.d/*
  # The package lives only in sid. Reuse the machine's own Debian archive address (the
  # first deb822 stanza whose URI ends in /debian) as a single deb-src sid entry, so no
  # mirror name is hard-coded here.
  local uri keyring
  uri=$(sed -nE 's#^URIs:[[:space:]]*([^[:space:]]*/debian)/?[[:space:]]*$#\1#p' \
          /etc/apt/sources.list.d/*.sources 2>/dev/null | head -1)
  if [ -z "$uri" ] && [ -f /etc/apt/sources.list ]; then
    uri=$(sed -nE 's#^deb[[:space:]]+(\[[^]]*\][[:space:]]+)?([^[:space:]]*/debian)/?[[:space:]].*#\2#p' \
            /etc/apt/sources.list | head -1)
  fi
  [ -n "$uri" ] || { echo "setup_kokkos: no Debian archive entry in /etc/apt to copy" >&2; exit 1; }
  keyring=/usr/share/keyrings/debian-archive-keyring.gpg
  {
    echo "Types: deb-src"
    echo "URIs: $uri"
    echo "Suites: sid"
    echo "Components: main"
    [ -f "$keyring" ] && echo "Signed-By: $keyring"
  } > "$apt_dir/sources.list.d/sid-src.sources"
  local apt_opts=(-o "Dir::Etc::SourceList=/dev/null" -o "Dir::Etc::SourceParts=$apt_dir/sources.list.d"
                  -o "Dir::State::Lists=$apt_dir/lists" -o "Dir::Cache=$apt_dir/cache")
  apt-get "${apt_opts[@]}" update -qq >&2
  (cd "$work" && apt-get "${apt_opts[@]}" source --download-only "kokkos=$version-2" >&2 ||
                 apt-get "${apt_opts[@]}" source --download-only kokkos >&2)
  local orig
  orig=$(ls "$work"/kokkos_"$version".orig.tar.* 2>/dev/null | head -1)
  [ -n "$orig" ] || { echo "setup_kokkos: no kokkos_$version orig tarball fetched" >&2; exit 1; }
  echo "setup_kokkos: unpacking $(basename "$orig")" >&2
  rm -rf "$src"; mkdir -p "$src"
  tar -xf "$orig" -C "$src" --strip-components=1
  echo "$src"
}

if [ -n "$source_dir" ]; then
  src=$(cd "$source_dir" && pwd)
else
  src=$(fetch_source)
fi
found=$(sed -nE 's/.*set\(Kokkos_VERSION_(MAJOR|MINOR|PATCH) ([0-9]+)\).*/\2/p' "$src/CMakeLists.txt" | paste -sd.)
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
