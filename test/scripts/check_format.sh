#!/usr/bin/env bash
# Fails when a tracked C++ file is not formatted with the checked-in .clang-format.
set -euo pipefail
cd "$1"
files=$(git ls-files '*.cpp' '*.hpp' '*.h')
[ -n "$files" ] || { echo "no C++ files tracked"; exit 1; }
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! echo "$files" | xargs clang-format --dry-run --Werror >"$log" 2>&1; then
  grep -E '(warning|error):' "$log" | sed -E 's/:[0-9]+:[0-9]+: (warning|error):.*//' | sort -u | head -50 || true
  echo "clang-format: the files above are not formatted; run 'make format'"
  exit 1
fi
echo "clang-format: $(echo "$files" | wc -l) files formatted"
