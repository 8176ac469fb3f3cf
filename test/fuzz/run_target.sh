#!/usr/bin/env bash
# Runs one libFuzzer target for a fixed time from its seed corpus (called by ctest, fuzz.<t>).
#   run_target.sh <fuzzer> <seed_dir> <work_dir> <artifact_dir> <seconds> [dict]
# Fails (non-zero) on any crash, sanitizer report, leak, timeout (-timeout per input) or
# out-of-memory; the offending input is left in <artifact_dir> and its path printed. Writes a
# one-line summary (executions, corpus size) to <work_dir>.summary.
set -uo pipefail
fuzzer=$1 seeds=$2 work=$3 artifacts=$4 seconds=$5 dict=${6:-}
name=$(basename "$fuzzer")
rm -rf "$work"
mkdir -p "$work" "$artifacts"
args=(-max_total_time="$seconds" -timeout=10 -rss_limit_mb=2560 -max_len=65536
      -print_final_stats=1 -artifact_prefix="$artifacts/")
[[ -n $dict && -f $dict ]] && args+=(-dict="$dict")
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
log="$work.log"
"$fuzzer" "${args[@]}" "$work" "$seeds" >"$log" 2>&1
rc=$?
execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
corpus=$(find "$work" -type f | wc -l)
if [[ $rc -eq 0 ]]; then
  printf '%-32s ok    %8s runs in %ss, corpus %s\n' "$name" "${execs:-?}" "$seconds" "$corpus" \
    >"$work.summary"
else
  printf '%-32s FAIL  exit %s, see %s and %s\n' "$name" "$rc" "$log" "$artifacts" >"$work.summary"
  tail -60 "$log"
fi
cat "$work.summary"
exit $rc
