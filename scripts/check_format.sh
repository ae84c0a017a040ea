#!/usr/bin/env bash
# Checks the C++ files against .clang-format with Debian's clang-format 14 (apt-get install
# clang-format-14), changing nothing: prints the diff of each file that clang-format would
# change and exits 1 if there is one (2 if no clang-format is found).
#   scripts/check_format.sh                    every tracked C++ file of src/, kernels/, tests/ and bench/
#   scripts/check_format.sh FILE...            those files
#   scripts/check_format.sh --fix [FILE...]    rewrite them instead (clang-format -i)
# CLANG_FORMAT=PATH picks the program; another version than 14 may format differently.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
# The repository's style, wherever the files are.
style="file:$root/.clang-format"
fix=0
if [[ "${1:-}" == "--fix" ]]; then
  fix=1
  shift
fi
format=${CLANG_FORMAT:-}
if [[ -z "$format" ]]; then
  for candidate in clang-format-14 clang-format; do
    if command -v "$candidate" >/dev/null; then
      format=$candidate
      break
    fi
  done
fi
if [[ -z "$format" ]] || ! command -v "$format" >/dev/null; then
  echo "check_format.sh: no clang-format${format:+ at $format}" \
       "(apt-get install clang-format-14, or set CLANG_FORMAT)" >&2
  exit 2
fi
if ! "$format" --version | grep -q 'version 14\.'; then
  echo "check_format.sh: warning: $("$format" --version) is not clang-format 14, which .clang-format is written for" >&2
fi
if [[ $# -gt 0 ]]; then
  files=("$@")
else
  cd "$root"
  mapfile -t files < <(git ls-files -- 'src/*.hpp' 'src/*.cpp' 'kernels/*.hpp' 'tests/*.hpp' 'tests/*.cpp' \
                                       'bench/*.hpp' 'bench/*.cpp')
fi
if [[ $fix -eq 1 ]]; then
  "$format" -i --style="$style" "${files[@]}"
  exit 0
fi
status=0
changed=0
for f in "${files[@]}"; do
  if ! diff -u --label "$f" --label "$f (clang-format)" "$f" \
      <("$format" --style="$style" --assume-filename="$f" < "$f"); then
    status=1
    changed=$((changed + 1))
  fi
done
if [[ $status -ne 0 ]]; then
  echo "check_format.sh: $changed of ${#files[@]} files differ from .clang-format" \
       "(scripts/check_format.sh --fix rewrites them)" >&2
fi
exit $status
