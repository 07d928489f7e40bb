#!/usr/bin/env bash
# Sanitizer stages: configures and builds the `asan` (AddressSanitizer +
# UndefinedBehaviorSanitizer) and `tsan` (ThreadSanitizer) CMake presets and
# runs their suites. Any sanitizer report fails the run: the runtimes abort on
# the first report (halt_on_error / -fno-sanitize-recover), and the test logs
# are searched for reports besides.
#
#   tools/sanitize.sh [asan|tsan ...]        (default: asan tsan)
#   SANITIZE_JOBS=2 SANITIZE_LABELS='unit|closedloop' tools/sanitize.sh asan
#   SANITIZE_ASAN_LABELS='unit|closedloop|hil' tools/sanitize.sh asan   (HIL too: one VM)
#   SANITIZE_TSAN_DIRS="tests/profile tests/timing tests/config tests/cia402 tests/socketcan" tools/sanitize.sh tsan
#   SANITIZE_SKIP_ROOMS="cia402;hal/cia402" tools/sanitize.sh   (leave half-written rooms out)
#
# What each covers, and why (docs/reliability.md):
#  * ASan + UBSan: every suite asked for (memory and UB bugs can be anywhere); the HIL
#    suite, when asked for, in ONE VM by tools/sanitize-hil.sh (which says what it leaves
#    out and why), the rest natively.
#  * TSan: only the test folders whose code runs more than one thread (TSan reports what two
#    threads do; a single-threaded test under it costs build time and proves nothing):
#    tests/profile (the profile writer thread), tests/timing (the telemetry ring, the RT
#    set-up's threads), tests/config (`aslpd run` with its writer thread and the SIGINT
#    path). Only those folders' targets (and what they link) are built.
# Both build -O1 -g1 (line tables for the reports; full -g and -O2 cost build time and
# find nothing more).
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
# tests/cia402: the holder thread (hold(), issue 20); tests/socketcan: the SYNC wire tap.
tsan_dirs=${SANITIZE_TSAN_DIRS:-tests/profile tests/timing tests/config tests/cia402 tests/socketcan}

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
  cmake --preset "$p" -DASLPD_BUILD_BENCHMARKS=OFF -DASLPD_SKIP_ROOMS="$skip" \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" >"$log" 2>&1 ||
    { cat "$log"; exit 1; }
  dirs=(.)
  [ "$p" = tsan ] && read -r -a dirs <<<"$tsan_dirs"
  built=1
  for d in "${dirs[@]}"; do
    # Building a folder of the tree builds its targets and what they depend on.
    cmake --build "build/$p/$d" -j"$jobs" >>"$log" 2>&1 || { built=0; break; }
  done
  if [ "$built" = 0 ]; then
    tail -40 "$log"
    echo "sanitize: $p build failed (log: $log)"
    exit 1
  fi
  t1=$(date +%s)
  rc=0
  native=$plabels
  hil=0
  if [[ "|$plabels|" == *"|hil|"* ]]; then
    hil=1
    native=$(tr '|' '\n' <<<"$plabels" | grep -vx hil | paste -sd'|')
  fi
  : >"build/$p.ctest.log"
  for d in "${dirs[@]}"; do
    ctest --test-dir "build/$p/$d" -j"$jobs" -L "$native" "${exclude[@]}" --output-on-failure \
      --output-log "build/$p.ctest.$(tr / _ <<<"$d").log" >>"$log" 2>&1 || rc=$?
    cat "build/$p.ctest.$(tr / _ <<<"$d").log" >>"build/$p.ctest.log"
  done
  t2=$(date +%s)
  if [ "$hil" = 1 ]; then
    # The whole HIL suite of this build in one VM, judged on its own (its log and
    # reports: build/$p.hil.log, build/$p/hil.ctest.log).
    tools/sanitize-hil.sh "$p" || rc=$?
  fi
  t3=$(date +%s)
  reports=$(grep -cE 'ERROR: (AddressSanitizer|LeakSanitizer)|WARNING: ThreadSanitizer|runtime error:|SUMMARY: (Address|Undefined|Thread|Leak)Sanitizer' \
    "build/$p.ctest.log" || true)
  ran=$(grep -oE '[0-9]+ tests failed out of [0-9]+|100% tests passed, 0 tests failed out of [0-9]+' "$log" |
    grep -oE '[0-9]+$' | awk '{ s += $1 } END { print s + 0 }')
  result=ok
  if ((rc != 0 || reports != 0)); then
    result=FAIL
    fail=1
    grep -E 'The following tests FAILED' -A30 "$log" | head -32 || true
    # What failed, not only that it did: CI shows the tail of the output.
    grep -E '^\[  FAILED  \] [A-Za-z_/0-9.]+ \(|: Failure$' -A3 "$log" | head -60 || true
    grep -E 'ERROR: (Address|Leak)Sanitizer|WARNING: ThreadSanitizer|runtime error:|SUMMARY: ' \
      "build/$p.ctest.log" | sort | uniq -c | head -20 || true
  fi
  summary+=("$(printf '%-5s build %5ss  tests %5ss  hil %5ss  %s tests  sanitizer reports: %s  %s' \
    "$p" $((t1 - t0)) $((t2 - t1)) $((t3 - t2)) "${ran:-?}" "$reports" "$result")")
done
printf '%s\n' "${summary[@]}"
exit $fail
