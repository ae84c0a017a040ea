#!/usr/bin/env bash
# Checks C++ files against .clang-format with Debian's clang-format 14 (apt-get install
# clang-format-14), changing nothing: prints each file that clang-format would change, with
# the diff, and exits 1 if there is one.
#   scripts/check_format.sh              every C++ file of src/, kernels/, tests/ and bench/
#   scripts/check_format.sh FILE...      those files
#   scripts/check_format.sh --fix [FILE...]   rewrite them instead (clang-format -i)
set -euo pipefail
cd "$(dirname "$0")/.."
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
if [[ -z "$format" ]]; then
  echo "check_format.sh: no clang-format (apt-get install clang-format-14, or set CLANG_FORMAT)" >&2
  exit 2
fi
if ! "$format" --version | grep -q 'version 14\.'; then
  echo "check_format.sh: warning: $("$format" --version) is not clang-format 14, whose output .clang-format fixes" >&2
fi
if [[ $# -gt 0 ]]; then
  files=("$@")
else
  mapfile -t files < <(git ls-files -- 'src/*.hpp' 'src/*.cpp' 'kernels/*.hpp' 'tests/*.hpp' \
                                       'tests/*.cpp' 'bench/*.hpp' 'bench/*.cpp')
fi
if [[ $fix -eq 1 ]]; then
  "$format" -i --style=file "${files[@]}"
  exit 0
fi
status=0
for f in "${files[@]}"; do
  if ! diff -u --label "$f" --label "$f (clang-format)" "$f" <("$format" --style=file --assume-filename="$f" < "$f"); then
    status=1
  fi
done
exit $status
