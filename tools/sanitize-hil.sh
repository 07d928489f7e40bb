#!/usr/bin/env bash
# The HIL suite of a sanitizer build (built by tools/sanitize.sh first) in one VM, judged as
# sanitize.sh judges its native suites: any test failure or any sanitizer report fails.
#
#   tools/sanitize-hil.sh asan          (or tsan)
#
# Called by tools/sanitize.sh when its labels include hil, and by .ci/run on its own, in the
# background, so the emulated VM (one vCPU: one host core) runs next to the TSan and fuzzing
# stages on the other core instead of leaving it idle for ~20 minutes.
# Left out under ASan: SANITIZE_ASAN_HIL_EXCLUDE (a ctest -E regex; default hil.run_config
# and hil.personalities): both run `aslpd run` over the same two HALs and virtual plants
# that hil.sim_can, hil.cia402, hil.cia402_real_arm and hil.fault_matrix run under ASan
# here; their config, profile, SIGINT and drive-personality paths run under ASan natively
# (tests/config, tests/cia402). run_config alone was a third of the ASan HIL time (~650 s
# of CI's 1858 s). Also hil.wall_clock: a timing test (the real master at 1 kHz against
# drives that keep 100 ms watchdogs on the wall clock), which ASan's 2x slowdown in an
# emulated VM next to the TSan stage turns into a test of the host; the wall-clock plant's
# code runs under ASan natively (tests/cia402 test_virtual_drives_wall_clock). The release
# stage (tools/test.sh) runs all three.
# Output: the suite's log in build/PRESET.hil.log, one summary line on stdout, and on a
# failure the failed tests, their assertion lines and the reports.
set -euo pipefail
cd "$(dirname "$0")/.."
p=${1:?usage: tools/sanitize-hil.sh asan|tsan}
exclude=()
if [ "$p" = asan ]; then
  x=${SANITIZE_ASAN_HIL_EXCLUDE-"^hil[.](run_config|personalities|wall_clock)\$"}
  [ -n "$x" ] && exclude=(-E "$x")
fi
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1}
log=build/$p.hil.log
ctlog=$PWD/build/$p/hil.ctest.log
t0=$(date +%s)
rc=0
: >"$ctlog"
tools/hil.sh "$p" "${exclude[@]}" --output-on-failure --output-log "$ctlog" >"$log" 2>&1 || rc=$?
[ -s "$ctlog" ] || rc=1
# grep exits 1 when it finds nothing: `|| true`, or pipefail + set -e would end the script
# here, silently, with exit 1 (seen: a clean suite reported as a failure).
reports=$({ grep -cE 'ERROR: (AddressSanitizer|LeakSanitizer)|WARNING: ThreadSanitizer|runtime error:|SUMMARY: (Address|Undefined|Thread|Leak)Sanitizer' \
  "$ctlog" "$log" || true; } | awk -F: '{ s += $NF } END { print s + 0 }')
ran=$({ grep -oE '[0-9]+ tests failed out of [0-9]+|100% tests passed, 0 tests failed out of [0-9]+' "$log" || true; } |
  { grep -oE '[0-9]+$' || true; } | awk '{ s += $1 } END { print s + 0 }')
result=ok
if ((rc != 0 || reports != 0)); then
  result=FAIL
  grep -E 'The following tests FAILED' -A10 "$log" | head -12 || true
  # What failed, not only that it did: CI shows the tail of the output.
  grep -E '^\[  FAILED  \] [A-Za-z_/0-9.]+ \(|: Failure$' -A3 "$log" | head -60 || true
  grep -E 'ERROR: (Address|Leak)Sanitizer|WARNING: ThreadSanitizer|runtime error:|SUMMARY: ' \
    "$ctlog" "$log" | sort | uniq -c | head -20 || true
  tail -3 "$log"
fi
printf '%-5s hil   %5ss  %s tests  sanitizer reports: %s  %s\n' "$p" $(($(date +%s) - t0)) \
  "${ran:-?}" "$reports" "$result"
[ "$result" = ok ]
