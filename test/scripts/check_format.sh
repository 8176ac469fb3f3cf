#!/usr/bin/env bash
# Fails when a tracked C++ file is not formatted with the checked-in .clang-format.
set -euo pipefail
cd "$1"
files=$(git ls-files '*.cpp' '*.hpp' '*.h')
[ -n "$files" ] || { echo "no C++ files tracked"; exit 1; }
if ! echo "$files" | xargs clang-format --dry-run --Werror 2>format.log; then
  grep 'warning:' format.log | sed 's/: warning.*//' | sort -u | head -50
  echo "clang-format: the files above are not formatted; run 'make format'"
  rm -f format.log
  exit 1
fi
rm -f format.log
echo "clang-format: $(echo "$files" | wc -l) files formatted"
