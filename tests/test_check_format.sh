#!/usr/bin/env bash
# scripts/check_format.sh on made-up files: a file in the style of .clang-format passes, one
# that is not fails with its diff, and --fix rewrites it so that it passes. Exit 77 (skipped)
# without clang-format 14.
set -euo pipefail
script="$(cd "$(dirname "$0")/.." && pwd)/scripts/check_format.sh"
command -v "${CLANG_FORMAT:-clang-format-14}" >/dev/null || { echo "no clang-format-14: skipped"; exit 77; }
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
printf 'int f(int& x) { return x; }\n' > "$dir/good.cpp"
printf 'int  f( int &x ){return x;}\n' > "$dir/bad.cpp"
"$script" "$dir/good.cpp"
if "$script" "$dir/bad.cpp" > "$dir/out" 2>&1; then echo "bad.cpp passed"; exit 1; fi
grep -q '^+int f(int& x) { return x; }$' "$dir/out" || { echo "no diff for bad.cpp:"; cat "$dir/out"; exit 1; }
"$script" --fix "$dir/bad.cpp"
"$script" "$dir/bad.cpp"
echo "check_format.sh: a formatted file passes, an unformatted one fails with its diff, --fix mends it"
