#!/usr/bin/env bash
# One check of a build's portable kernels, on a machine without network: builds, runs the
# test suite, benchmarks the step, runs the vibrated paper scene with the portable kernels
# and compares it with a host-kernel (OpenMP) run of the same packing, then prints one
# table. docs/gpu.md says how to use it and what to expect.
#
#   bench/device_check.sh [options]
#   --backend cuda|openmp  cuda (default): a CUDA build of Tremor (preset cuda) against a
#                       CUDA Kokkos, compared with an OpenMP build from the same Kokkos
#                       source; openmp: the default host build (preset openmp), its portable
#                       kernels where a GPU would run, its host kernels as the reference.
#                       The same steps either way, so the script is exercised on every CI run.
#   --reduced           CI sizes: tiles "2 4", an ensemble of 8, 20000 compared steps, no
#                       `tremor batch` case (minutes on 2 cores)
#   --kokkos-root DIR   a CUDA Kokkos install (default: $Kokkos_ROOT, else .deps/kokkos-cuda)
#   --kokkos-src PATH   Kokkos source (folder or release tarball) to build when no install is
#                       given (default .deps/kokkos-src; scripts/setup_kokkos.sh --source-only)
#   --arch NAME         Kokkos GPU architecture (default HOPPER90: H100/H200)
#   --jobs N            build parallelism (default: nproc)
#   --test-time S       wall-clock limit of the ctest run in seconds (default 150; 0 skips it)
#   --tiles LIST        tiles per direction of the large cells (default "10 28": N ~ 1.3e5, 1e6)
#   --copies K          systems of the ensemble case (default 256)
#   --steps N           shear steps of the compared runs (default 200000)
#   --work DIR          build and result folder (default build/device)
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
backend=cuda reduced=0
kokkos_root=${Kokkos_ROOT:-}
kokkos_src="$root/.deps/kokkos-src"
arch=HOPPER90 jobs=$(nproc) test_time=150 tiles="10 28" copies=256 steps=200000 work="$root/build/device"
while [ $# -gt 0 ]; do
  case "$1" in
    --backend) backend=${2:?}; shift ;;
    --reduced) reduced=1 ;;
    --kokkos-root) kokkos_root=${2:?}; shift ;;
    --kokkos-src) kokkos_src=${2:?}; shift ;;
    --arch) arch=${2:?}; shift ;;
    --jobs) jobs=${2:?}; shift ;;
    --test-time) test_time=${2:?}; shift ;;
    --tiles) tiles=${2:?}; shift ;;
    --copies) copies=${2:?}; shift ;;
    --steps) steps=${2:?}; shift ;;
    --work) work=${2:?}; shift ;;
    -h|--help) sed -n '2,27p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "device_check: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
case "$backend" in cuda|openmp) ;; *) echo "device_check: --backend must be cuda or openmp" >&2; exit 2 ;; esac
if [ $reduced = 1 ]; then
  tiles="2 4" copies=8 steps=20000
fi
mkdir -p "$work"
log="$work/device_check.log"
: > "$log"
step_times=()
stamp() { date +%s; }
run_step() {  # name, command...: runs it with its output in the log, records its duration
  local name=$1 t0 rc=0
  shift
  t0=$(stamp)
  echo "device_check: $name ..." >&2
  "$@" >> "$log" 2>&1 || rc=$?
  step_times+=("$(printf '%-28s %5d s  (exit %d)' "$name" $(( $(stamp) - t0 )) "$rc")")
  return $rc
}
fail() { echo "device_check: $1 (log: $log)" >&2; tail -40 "$log" >&2; exit 1; }
has_kokkos() { [ -f "$1/lib/cmake/Kokkos/KokkosConfig.cmake" ] || [ -f "$1/lib64/cmake/Kokkos/KokkosConfig.cmake" ]; }
cd "$root"

# ---- The builds: the one under test, and the host-kernel reference.
if [ "$backend" = cuda ]; then
  command -v nvcc > /dev/null || export PATH="/usr/local/cuda/bin:$PATH"
  command -v nvcc > /dev/null || fail "no nvcc on PATH or in /usr/local/cuda/bin"
  if [ -z "$kokkos_root" ] && has_kokkos "$root/.deps/kokkos-cuda"; then kokkos_root="$root/.deps/kokkos-cuda"; fi
  if [ -z "$kokkos_root" ]; then
    [ -e "$kokkos_src" ] || fail "no Kokkos install given and no Kokkos source at $kokkos_src"
    run_step "kokkos build (cuda)" env TREMOR_DEPS="$work/deps" \
      "$root/scripts/setup_kokkos.sh" --cuda --arch "$arch" --source "$kokkos_src" --jobs "$jobs" ||
      fail "the CUDA Kokkos build failed"
    kokkos_root=$(ls -d "$work"/deps/kokkos-*-cuda | head -1)
  fi
  has_kokkos "$kokkos_root" || fail "no Kokkos install at $kokkos_root"
  build=build/cuda
  run_step "tremor configure (cuda)" env Kokkos_ROOT="$kokkos_root" cmake --preset cuda ||
    fail "configure failed"
  # The programs first, so that a slow test build still leaves a benchmark to run.
  run_step "tremor build (tremor, bench)" cmake --build "$build" -j "$jobs" --target tremor bench_throughput ||
    fail "the CUDA build failed"
  # The reference: an OpenMP build of `tremor` from the same Kokkos source (no network here).
  reference=""
  if [ -e "$kokkos_src" ] &&
     run_step "kokkos build (openmp)" env TREMOR_DEPS="$work/deps" \
       "$root/scripts/setup_kokkos.sh" --openmp --source "$kokkos_src" --jobs "$jobs"; then
    openmp_root=$(ls -d "$work"/deps/kokkos-*-openmp | head -1)
    if run_step "reference configure" cmake -S . -B "$work/openmp" -G Ninja -DCMAKE_BUILD_TYPE=Release \
         -DCMAKE_CXX_STANDARD=20 -DKokkos_ROOT="$openmp_root" -DTREMOR_ENABLE_TESTS=OFF -DTREMOR_ENABLE_BENCH=OFF &&
       run_step "reference build" cmake --build "$work/openmp" -j "$jobs" --target tremor; then
      reference="$work/openmp/tremor"
    fi
  fi
  test_kernels=portable
else
  build=build/openmp
  run_step "tremor build (openmp)" bash -c "scripts/setup.sh && cmake --preset openmp && cmake --build --preset openmp -j $jobs" ||
    fail "the OpenMP build failed"
  reference="$build/tremor"
  test_kernels=portable
fi
tremor="$build/tremor"
bench="$build/bench/bench_throughput"

# ---- The tests (a CUDA build's tests run the portable kernels, the only ones it has).
tests="not run"
if [ "$test_time" -gt 0 ]; then
  if run_step "tests build" cmake --build "$build" -j "$jobs"; then
    label=""
    [ "$backend" = openmp ] && label="-L portable"
    # shellcheck disable=SC2086
    run_step "ctest $label" env OMP_PROC_BIND=false timeout "$test_time" ctest --test-dir "$build" --timeout 120 \
      -j "$jobs" $label --output-on-failure --output-junit "$work/ctest.xml" || true
    tests=$(grep -E 'tests passed|tests failed' "$log" | tail -1)
    [ -n "$tests" ] || tests="cut off after $test_time s"
  else
    tests="test build failed (see $log)"
  fi
fi

# ---- The step's throughput.
gpu_log="$work/gpu_memory.csv"
memory_pid=""
if [ "$backend" = cuda ] && command -v nvidia-smi > /dev/null; then
  nvidia-smi --query-gpu=memory.used --format=csv,noheader,nounits -lms 250 > "$gpu_log" 2>/dev/null &
  memory_pid=$!
fi
results=()
cache="$work/packing.bin"
for t in $tiles; do
  out="$work/bench_tiles$t.csv"
  filter="^shear/(paper_novib|tiled_${t}x${t})/"
  [ "$t" = "${tiles%% *}" ] || filter="^shear/tiled_${t}x${t}/"
  run_step "bench tiles=$t" "$bench" --kernels=$test_kernels --tiles="$t" --packing-cache="$cache" \
    --benchmark_filter="$filter" --benchmark_out="$out" --benchmark_out_format=csv || true
  results+=("$out")
done
out="$work/bench_ensemble.csv"
run_step "bench ensemble K=$copies" "$bench" --kernels=$test_kernels --copies="$copies" --packing-cache="$cache" \
  --benchmark_filter="^ensemble/(novib|gamma10)/$copies/" --benchmark_out="$out" --benchmark_out_format=csv || true
results+=("$out")
# Whole runs (docs/batch.md): K points of the paper cell, 5000 shear steps each from one
# packing, through `tremor batch --layout ensemble`: the kernels above plus every point's
# events (thermo, samples, checks) and files. Its last progress line gives the rate.
batch_rate="n/a"
batch_dir="$work/batch"
rm -rf "$batch_dir"
mkdir -p "$batch_dir/scenes"
if [ $reduced = 0 ] &&
   run_step "batch: packing" "$tremor" run inputs/paper_novib.toml --set time.steps=1 --kernels "$test_kernels" \
     --set output.checkpoint_every=0 --out "$batch_dir/prep" --quiet; then
  for k in $(seq 1 "$copies"); do
    "$tremor" check inputs/paper_novib.toml --set prepare.mode=file \
      --set "prepare.packing=\"$batch_dir/prep/packing.h5\"" --set time.steps=5000 \
      --set "drive.inertial_number=$(awk -v k="$k" -v n="$copies" 'BEGIN { print 1e-3 * (1 + k / n) }')" \
      --set neighbor.sort_every=0 --set output.checkpoint_every=0 > "$batch_dir/scenes/p$k.toml"
  done
  if run_step "batch: $copies runs" "$tremor" batch "$batch_dir"/scenes/p*.toml --out "$batch_dir/runs" \
       --layout ensemble --kernels "$test_kernels"; then
    batch_rate=$(grep '^batch ' "$log" | tail -1 | awk '{ print $(NF-4) }')
  fi
fi
[ -z "$memory_pid" ] || kill "$memory_pid" 2>/dev/null || true
peak="n/a"
[ -s "$gpu_log" ] && peak="$(sort -n "$gpu_log" | tail -1) MiB"

# ---- The physics: the vibrated paper scene, the same packing, the two builds (or sets).
compare_dir="$work/compare"
rm -rf "$compare_dir"
mkdir -p "$compare_dir"
compared="not run"
declare -A mu=() mu_err=() gap=() gap_err=() rate=()
analyse() {  # name, run dir: mu_wall and the gap with their block errors (tremor analyze --json)
  local json
  json=$("$tremor" analyze "$2" --from-strain "$from_strain" --json 2> /dev/null) || return 1
  mu[$1]=$(sed -nE 's/.*"mu_wall": \{"value": ([^,]+), "error": ([^}]+)\}.*/\1/p' <<< "$json")
  mu_err[$1]=$(sed -nE 's/.*"mu_wall": \{"value": ([^,]+), "error": ([^}]+)\}.*/\2/p' <<< "$json")
  gap[$1]=$(sed -nE 's/.*"gap": \{"value": ([^,]+), "error": ([^}]+)\}.*/\1/p' <<< "$json")
  gap_err[$1]=$(sed -nE 's/.*"gap": \{"value": ([^,]+), "error": ([^}]+)\}.*/\2/p' <<< "$json")
}
# Shear from a packing file for $steps steps, sampled often enough for block errors.
shear_scene() {  # packing file -> the scene on stdout
  "$tremor" check inputs/paper_gamma10.toml --set prepare.mode=file --set "prepare.packing=\"$1\"" \
    --set time.steps="$steps" --set output.checkpoint_every=0 --set sample.every=100 --set output.thermo_every=500
}
if [ -n "${reference:-}" ] &&
   run_step "compare: packing" "$reference" run inputs/paper_gamma10.toml --kernels host --set time.steps=1 \
     --set output.checkpoint_every=0 --out "$compare_dir/prep" --quiet; then
  shear_scene "$compare_dir/prep/packing.h5" > "$compare_dir/scene.toml"
  # The window: the second half of the run, in strain.
  strain=$("$tremor" check "$compare_dir/scene.toml" | sed -nE 's/^# strain +=[[:space:]]+([^[:space:]]+).*/\1/p')
  from_strain=$(awk -v s="$strain" 'BEGIN { print s / 2 }')
  t0=$(stamp)
  run_step "compare: $test_kernels ($backend)" "$tremor" run "$compare_dir/scene.toml" --kernels "$test_kernels" \
    --out "$compare_dir/test" --quiet || true
  rate[test]=$(( $(stamp) - t0 ))
  t0=$(stamp)
  run_step "compare: host (openmp)" "$reference" run "$compare_dir/scene.toml" --kernels host \
    --out "$compare_dir/reference" --quiet || true
  rate[reference]=$(( $(stamp) - t0 ))
  if analyse test "$compare_dir/test" && analyse reference "$compare_dir/reference" &&
     [ -n "${mu[test]}" ] && [ -n "${mu[reference]}" ]; then
    compared=$(awk -v a="${mu[test]}" -v ea="${mu_err[test]}" -v b="${mu[reference]}" -v eb="${mu_err[reference]}" \
      'BEGIN { s = sqrt(ea * ea + eb * eb); d = (a - b) / (s > 0 ? s : 1e-300);
               printf "%.2f standard errors apart: %s", d, (d <= 2 && d >= -2) ? "agree" : "DIFFER" }')
  else
    compared="analysis failed (see $log)"
  fi
else
  compared="no reference build"
fi

# ---- The table.
gpu=$(nvidia-smi --query-gpu=name --format=csv,noheader 2>/dev/null | head -1 || true)
echo
echo "Tremor device check: backend $backend${gpu:+ ($gpu)}, kernels $test_kernels, $(git -C "$root" rev-parse --short HEAD 2>/dev/null)"
for s in "${step_times[@]}"; do echo "  $s"; done
echo "  tests: $tests"
echo
# Google Benchmark's CSV: a header row naming the columns (user counters included, quoted),
# then one row per run; a label may hold commas inside its quotes, so the fields are split
# here rather than with -F, (plain awk: mawk has no FPAT).
awk -v peak="$peak" -v backend="$backend" '
  function split_csv(line, out,    n, i, c, field, quoted) {
    n = 0; field = ""; quoted = 0
    for (i = 1; i <= length(line); ++i) {
      c = substr(line, i, 1)
      if (c == "\"") { quoted = !quoted; continue }
      if (c == "," && !quoted) { out[++n] = field; field = ""; continue }
      field = field c
    }
    out[++n] = field
    return n
  }
  /^name,/ { m = split_csv($0, h); for (i = 1; i <= m; ++i) col[h[i]] = i; header = 1; next }
  header && /^"(shear|ensemble)\// {
    split_csv($0, f)
    name = f[1]
    if (name ~ /_(mean|stddev|cv|median)$/) next
    if (name ~ /^shear\//) { sub(/^shear\//, "", name); sub(/\/.*/, "", name) } else sub(/\/iterations.*/, "", name)
    rows[++n] = sprintf("%-22s %9d %12.4g %10.3g %-8s %s", name, f[col["N"]], f[col["p_steps/s"]],
                        f[col["dt"]], backend, peak)
  }
  END {
    printf "%-22s %9s %12s %10s %-8s %s\n", "case", "N", "p-steps/s", "dt", "backend", "device memory (peak)"
    for (i = 1; i <= n; ++i) print rows[i]
  }' "${results[@]}"
[ $reduced = 1 ] || printf "%-22s %9s %12s\n" "batch/$copies runs" "$((copies * 1300))" "$batch_rate"
echo
echo "paper_gamma10 from one packing, $steps shear steps, window from strain $(printf '%.3g' "${from_strain:-0}"):"
printf "  %-26s %-22s %-22s %s\n" "run" "mu_wall" "gap H" "wall time"
for r in test reference; do
  [ -n "${mu[$r]:-}" ] || continue
  name="$test_kernels ($backend)"
  [ $r = reference ] && name="host (openmp)"
  printf "  %-26s %-22s %-22s %s s\n" "$name" "$(printf '%.4f +- %.4f' "${mu[$r]}" "${mu_err[$r]}")" \
    "$(printf '%.3f +- %.3f' "${gap[$r]}" "${gap_err[$r]}")" "${rate[$r]}"
done
echo "  mu_wall: $compared"
echo
echo "log: $log"
case "$compared" in *DIFFER*|*failed*) exit 1 ;; esac
case "$tests" in *failed*) exit 1 ;; esac
exit 0
