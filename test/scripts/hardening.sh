#!/usr/bin/env bash
# Hardening checks (docs/hardening.md), run by `make test`. One sanitizer build serves both steps:
# build-hardening/ (Clang, -DMAPFUSE_FUZZ=ON: AddressSanitizer + UndefinedBehaviorSanitizer on every
# target, libFuzzer coverage in the libraries), so CI compiles the project twice, not three times.
#   1. asan: the unit tests of every module under ASan + UBSan
#   2. fuzz: every libFuzzer target for FUZZ_SECONDS from a seed corpus made from the shared data,
#      two at a time, plus the saved regression inputs
# Prints a summary and exits non-zero on any finding (a sanitizer report, a crash, a leak, a
# fuzzer timeout or out-of-memory, a failing test).
#
#   test/scripts/hardening.sh [asan|fuzz]...     default: both
#   env: JOBS (2), FUZZ_SECONDS (60), MAPFUSE_DATA (../shared/data beside the clone),
#        HARDENING_BUILD (build-hardening), HARDENING_MODULES (";"-separated MAPFUSE_MODULES;
#        default: all)
set -uo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
jobs=${JOBS:-2}
fuzz_seconds=${FUZZ_SECONDS:-60}
steps=("$@")
[[ ${#steps[@]} -eq 0 ]] && steps=(asan fuzz)
export MAPFUSE_DATA=${MAPFUSE_DATA:-$(cd "$root/.." && pwd)/shared/data}
supp="$root/test/scripts/sanitizer"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$supp/ubsan.supp"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"

summary=()
failed=0
stamp() { date +%s; }
record() {  # step status seconds detail
  summary+=("$(printf '%-6s %-4s %5ss  %s' "$1" "$2" "$3" "$4")")
  [[ $2 == ok ]] || failed=1
}

bdir=${HARDENING_BUILD:-build-hardening}
blog=$bdir.log
configure() {  # once per build folder; later runs only rebuild what changed
  [[ -f $bdir/CMakeCache.txt ]] && return 0
  local modules_flag=()
  [[ -n ${HARDENING_MODULES:-} ]] && modules_flag=(-DMAPFUSE_MODULES="$HARDENING_MODULES")
  cmake -S . -B "$bdir" -DCMAKE_BUILD_TYPE=Release -DCMAKE_C_COMPILER=clang \
    -DCMAKE_CXX_COMPILER=clang++ -DMAPFUSE_FUZZ=ON -DMAPFUSE_WERROR=OFF \
    -DMAPFUSE_BUILD_BENCHMARKS=OFF "${modules_flag[@]}" >"$blog" 2>&1
}

# Unit tests under ASan+UBSan. Excluded: tests that only repeat a covered code path on much more
# data, or run it twice to compare (each module keeps its other tests), since ASan makes them
# several times slower. The second group took 2600 of the 5800 test-seconds of a full run
# (docs/hardening.md "What the asan step leaves out").
asan_exclude='FullKitchen|FullSequence|WholeKitchen|LongRun|Determinism'
asan_exclude+='|SameInputGivesTheSameOutput|DeterministicForASeed|ReusableAndDeterministic/gicp'
asan_exclude+='|First150KitchenFrames|LoopsAreFoundAndVerifiedOnARealRevisit|LabMeetsTheIssue7Targets'
asan_exclude+='|KitchenSplitLinksByAppearance'
# LeakSanitizer's own tracer crashes at these tests' exit when Mesa's GL driver is preloaded
# ("Tracer caught signal 11" after the test passed, every time); without the preload they pass.
# They render nothing, so they run in a second pass without it.
asan_no_preload='PriorGateDropsMatchesThatDisagree|LinkVerifierTest'
run_asan() {
  local t0; t0=$(stamp)
  configure || { record asan FAIL $(($(stamp) - t0)) "configure failed ($blog)"; return; }
  # Every module's unit-test program (and the plugin the core tests load).
  local targets
  targets=$(cmake --build "$bdir" --target help | sed -n 's/^\.\.\. \(mapfuse_[a-z_]*_tests\)$/\1/p' |
    grep -v integration | tr '\n' ' ')
  if ! cmake --build "$bdir" -j"$jobs" --target $targets >>"$blog" 2>&1; then
    record asan FAIL $(($(stamp) - t0)) "build failed ($blog)"
    return
  fi
  local labels
  labels=$(echo "$targets" | tr ' ' '\n' | sed -n 's/^mapfuse_\(.*\)_tests$/\1/p' | paste -sd'|')
  local log=$bdir/hardening-asan.log
  # VTK's off-screen window loads Mesa's GL driver and unloads it before exit, so LeakSanitizer
  # reports the driver's allocations from "<unknown module>", which no suppression can name.
  # Preloaded, the driver stays loaded and its memory stays reachable.
  local gl_driver
  gl_driver=$(ls /usr/lib/*/dri/swrast_dri.so 2>/dev/null | head -n 1)
  (cd "$bdir" && LD_PRELOAD=${gl_driver:+$gl_driver} ctest -j"$jobs" -L "^($labels)\$" -LE integration \
    -E "$asan_exclude|$asan_no_preload" --timeout 900 --output-on-failure >"$root/$log" 2>&1)
  local rc=$?
  local log2=$bdir/hardening-asan-no-preload.log
  (cd "$bdir" && ctest -j"$jobs" -L "^($labels)\$" -LE integration -R "$asan_no_preload" \
    -E "$asan_exclude" --timeout 900 --output-on-failure >"$root/$log2" 2>&1) || rc=1
  local line; line=$(grep -E 'tests passed|tests failed' "$log" | tail -1)
  local line2; line2=$(grep -E 'tests passed|tests failed' "$log2" | tail -1)
  [[ -n $line2 ]] && line+="; without the GL driver preloaded: $line2"
  if [[ $rc -eq 0 ]]; then
    record asan ok $(($(stamp) - t0)) "modules ${labels//|/, }: $line"
  else
    record asan FAIL $(($(stamp) - t0)) "$line ($log, $log2)"
    grep -hE '^\s+[0-9]+ - ' "$log" "$log2" | head -20
  fi
}

run_fuzz() {
  local t0; t0=$(stamp)
  configure || { record fuzz FAIL $(($(stamp) - t0)) "configure failed ($blog)"; return; }
  cmake -B "$bdir" -DMAPFUSE_FUZZ_SECONDS="$fuzz_seconds" >>"$blog" 2>&1
  if ! cmake --build "$bdir" -j"$jobs" --target mapfuse_fuzzers >>"$blog" 2>&1; then
    record fuzz FAIL $(($(stamp) - t0)) "build failed ($blog)"
    return
  fi
  rm -f "$bdir"/test/fuzz/work/*.summary
  local log=$bdir/hardening-fuzz.log
  (cd "$bdir" && ctest -j"$jobs" -L fuzz --timeout 1800 --output-on-failure >"$root/$log" 2>&1)
  local rc=$?
  local line; line=$(grep -E 'tests passed|tests failed' "$log" | tail -1)
  cat "$bdir"/test/fuzz/work/*.summary 2>/dev/null | sed 's/^/         /'
  if [[ $rc -eq 0 ]]; then
    record fuzz ok $(($(stamp) - t0)) "$line, ${fuzz_seconds}s per target"
  else
    record fuzz FAIL $(($(stamp) - t0)) "$line ($log; inputs in $bdir/test/fuzz/artifacts/)"
    grep -E '^\s+[0-9]+ - ' "$log" | head -20
  fi
}

for step in "${steps[@]}"; do
  case $step in
    asan) run_asan ;;
    fuzz) run_fuzz ;;
    *) echo "hardening.sh: unknown step '$step' (asan, fuzz)" >&2; exit 2 ;;
  esac
done

echo "== mapfuse hardening summary"
printf '%s\n' "${summary[@]}"
exit $failed
