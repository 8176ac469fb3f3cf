#!/usr/bin/env bash
# A build folder configured by an earlier version cached MAPFUSE_MODULES as the whole module list
# of its day (no codec). Configuring today's tree in it must build every module, codec included,
# instead of failing on "target mapfuse::codec not found"; a real subset stays a subset.
#   test/scripts/module_cache.sh SOURCE_DIR
set -euo pipefail
src=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
old='core;io;registration;detection;graph;fusion;mapping;render;sim;eval;net;pipeline;web'
flags=(-DCMAKE_BUILD_TYPE=Release -DMAPFUSE_BUILD_TESTS=OFF -DMAPFUSE_BUILD_BENCHMARKS=OFF)
if ! cmake -S "$src" -B "$tmp/old" "${flags[@]}" -DMAPFUSE_MODULES="$old" >"$tmp/old.log" 2>&1; then
  echo "FAIL: configuring with an earlier version's full module list failed:"; tail -20 "$tmp/old.log"
  exit 1
fi
grep -q '^MAPFUSE_MODULES:STRING=all$' "$tmp/old/CMakeCache.txt" ||
  { echo "FAIL: the earlier full list was not turned into 'all'"; grep MAPFUSE_MODULES "$tmp/old/CMakeCache.txt"; exit 1; }
targets=$(cmake --build "$tmp/old" --target help)
grep -q 'mapfuse_codec' <<<"$targets" ||
  { echo "FAIL: no mapfuse_codec target with the earlier full list"; exit 1; }
cmake -S "$src" -B "$tmp/sub" "${flags[@]}" -DMAPFUSE_MODULES='core;io' >"$tmp/sub.log" 2>&1 ||
  { echo "FAIL: configuring the subset core;io failed:"; tail -20 "$tmp/sub.log"; exit 1; }
grep -q '^MAPFUSE_MODULES:STRING=core;io$' "$tmp/sub/CMakeCache.txt" ||
  { echo "FAIL: the subset core;io was changed"; exit 1; }
targets=$(cmake --build "$tmp/sub" --target help)
if grep -q 'mapfuse_registration' <<<"$targets"; then
  echo "FAIL: the subset core;io configured modules it does not name"; exit 1
fi
echo "ok: an earlier full module list reads as all (codec built); the subset core;io stays a subset"
