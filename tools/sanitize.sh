#!/usr/bin/env bash
# Sanitizer stages: configures and builds the `asan` (AddressSanitizer +
# UndefinedBehaviorSanitizer) and `tsan` (ThreadSanitizer) CMake presets and
# runs the unit and closed-loop suites under each. Any sanitizer report fails
# the run: the runtimes abort on the first report (halt_on_error /
# -fno-sanitize-recover), and the test logs are searched for reports besides.
#
#   tools/sanitize.sh [asan|tsan ...]        (default: asan tsan)
#   SANITIZE_JOBS=2 SANITIZE_LABELS='unit|closedloop' tools/sanitize.sh asan
#   SANITIZE_SKIP_ROOMS="cia402;hal/cia402" tools/sanitize.sh   (leave half-written rooms out)
#   SANITIZE_ASAN_LABELS='unit|closedloop|hil' tools/sanitize.sh asan   (HIL in the VM under ASan too)
#
# Tests that interpose malloc/operator new are left out of sanitizer builds by
# their CMakeLists (`if(NOT CMAKE_CXX_FLAGS MATCHES "sanitize")`); the list is
# in docs/reliability.md.
set -euo pipefail
cd "$(dirname "$0")/.."
presets=("$@")
((${#presets[@]})) || presets=(asan tsan)
jobs=${SANITIZE_JOBS:-$(nproc)}
labels=${SANITIZE_LABELS:-unit|closedloop}

tools/install-deps.sh >/dev/null
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1}
fail=0
summary=()
for p in "${presets[@]}"; do
  t0=$(date +%s)
  log=build/$p.sanitize.log
  mkdir -p build
  # The asan preset carries -fno-sanitize=vptr (UBSan's vptr check needs RTTI,
  # which firmware/ and the tick path of hal/ are built without) and
  # -Wno-error=maybe-uninitialized,conversion (g++ 12's instrumentation defeats
  # its own flow/range analysis: seen in libstdc++'s <regex> and at
  # sim/virtual_drives; still printed, still errors in the release build).
  # Benchmarks are not tests and the install test re-builds a consumer:
  # both are left out of sanitizer builds.
  skip="install${SANITIZE_SKIP_ROOMS:+;$SANITIZE_SKIP_ROOMS}"
  # Left out under TSan only, both run in the release stage:
  #  RtSetupPosix.Pretouch...: counts this thread's page faults; TSan's runtime
  #   maps shadow memory for a new thread on the creating thread (574 faults seen).
  #  ProfileKill...: forks a saver from a multi-threaded process (TSan's own
  #   background thread); TSan does not support work in such a child (it hung).
  exclude=()
  [ "$p" = tsan ] && exclude=(-E '^(RtSetupPosix\.PretouchFaultsPagesInAndTheCounterIsPerThread|ProfileKill\.FileIsAlwaysACompleteOldOrNewProfile)$')
  plabels=$labels
  [ "$p" = asan ] && plabels=${SANITIZE_ASAN_LABELS:-$labels}
  cmake --preset "$p" -DASLPD_BUILD_BENCHMARKS=OFF -DASLPD_SKIP_ROOMS="$skip" >"$log" 2>&1 ||
    { cat "$log"; exit 1; }
  if ! cmake --build --preset "$p" -j"$jobs" >>"$log" 2>&1; then
    tail -40 "$log"
    echo "sanitize: $p build failed (log: $log)"
    exit 1
  fi
  t1=$(date +%s)
  rc=0
  ctest --preset "$p" -j"$jobs" -L "$plabels" "${exclude[@]}" --output-log "build/$p.ctest.log" >>"$log" 2>&1 || rc=$?
  t2=$(date +%s)
  reports=$(grep -cE 'ERROR: (AddressSanitizer|LeakSanitizer)|WARNING: ThreadSanitizer|runtime error:|SUMMARY: (Address|Undefined|Thread|Leak)Sanitizer' \
    "build/$p.ctest.log" || true)
  ran=$(grep -oE '[0-9]+ tests failed out of [0-9]+|100% tests passed, 0 tests failed out of [0-9]+' "$log" | tail -1)
  result=ok
  if ((rc != 0 || reports != 0)); then
    result=FAIL
    fail=1
    grep -E 'The following tests FAILED' -A30 "$log" | head -32 || true
    grep -E 'ERROR: (Address|Leak)Sanitizer|WARNING: ThreadSanitizer|runtime error:|SUMMARY: ' \
      "build/$p.ctest.log" | sort | uniq -c | head -20 || true
  fi
  summary+=("$(printf '%-5s build %5ss  tests %5ss  %s  sanitizer reports: %s  %s' "$p" $((t1 - t0)) \
    $((t2 - t1)) "${ran:-?}" "$reports" "$result")")
done
printf '%s\n' "${summary[@]}"
exit $fail
