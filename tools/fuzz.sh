#!/usr/bin/env bash
# Fuzzing stage: builds the libFuzzer targets of tests/fuzz with clang 14 in
# build/fuzz (ASan + UBSan, coverage-instrumented libraries, asserts on) and
# runs each for a bounded time on a copy of its seed corpus. Fails on any
# crash, leak, timeout, out-of-memory or sanitizer report; prints a table of
# executions and coverage (libFuzzer's final #execs, cov:, ft:) per target.
#
#   tools/fuzz.sh [seconds-per-target] [target...]     (default 30 s, all targets)
#   FUZZ_SECONDS=60 FUZZ_JOBS=2 FUZZ_PARALLEL=2 tools/fuzz.sh   (build jobs; targets at a time)
#   FUZZ_SKIP_ROOMS="cia402" tools/fuzz.sh      (leave a half-written room out)
#
# A crashing input is left in build/fuzz/findings/<target>/; to make it a
# regression test copy it into tests/fuzz/regressions/<target>/ (replayed by the
# fuzz.replay.<target> gtest in every build).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
seconds=${1:-${FUZZ_SECONDS:-30}}
shift || true
targets=("$@")
((${#targets[@]})) || targets=(plant_server sim_can_hal socketcan_error config trajectory profile cia402_master
  virtual_drives canlog)
build=${FUZZ_BUILD_DIR:-$root/build/fuzz}
jobs=${FUZZ_JOBS:-2}

tools/install-deps.sh >/dev/null
mkdir -p "$build"  # its logs sit next to it: a fresh clone has no build/ yet
t0=$(date +%s)
# -fno-sanitize=vptr: the real-time rooms build without RTTI (-fno-rtti), which
# UBSan's vptr check needs. -Wno-error=unused-const-variable: clang 14 warns
# about an unused constant g++ 12 does not (tools/config/src/config_load.cpp
# kInf); warnings stay on and printed, only that one is not an error here.
flags="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize=vptr -fno-sanitize-recover=all"
flags+=" -fno-omit-frame-pointer -Wno-error=unused-const-variable"
cmake -S . -B "$build" -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DCMAKE_CXX_FLAGS="$flags" \
  -DASLPD_BUILD_BENCHMARKS=OFF -DASLPD_SKIP_ROOMS="${FUZZ_SKIP_ROOMS:-}" >"$build.configure.log" 2>&1 || { cat "$build.configure.log"; exit 1; }
cmake --build "$build" -j"$jobs" --target $(printf 'fuzz_%s ' "${targets[@]}") >"$build.build.log" 2>&1 ||
  { tail -50 "$build.build.log"; echo "fuzz: build failed (log: $build.build.log)"; exit 1; }
t1=$(date +%s)
echo "fuzz: built ${#targets[@]} targets in $((t1 - t0)) s; running each for ${seconds} s"

# The config and profile targets write scratch files: keep them in memory.
scratch=$(mktemp -d "$( [ -w /dev/shm ] && echo /dev/shm || echo "${TMPDIR:-/tmp}")/aslpd-fuzz.XXXXXX")
trap 'rm -rf "$scratch"' EXIT
export TMPDIR=$scratch
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
# Targets run side by side, FUZZ_PARALLEL at a time (default: one per core), each in its
# own work folder and log; each still gets its full time.
par=${FUZZ_PARALLEL:-$(nproc)}
run_target() {
  local t=$1
  # Its own scratch folder: two targets side by side must not share file names.
  export TMPDIR=$scratch/$t
  mkdir -p "$TMPDIR"
  local work=$build/run/$t
  local findings=$build/findings/$t
  rm -rf "$work"
  mkdir -p "$work/corpus" "$findings"
  cp "tests/fuzz/corpus/$t"/* "$work/corpus/"
  local log=$build/run/$t.log
  local start rc=0
  start=$(date +%s)
  # -timeout: one input taking > 10 s is a hang; -rss_limit_mb: > 2 GB is a finding.
  local dict=()
  [ -f "tests/fuzz/dict/$t.dict" ] && dict=(-dict="$root/tests/fuzz/dict/$t.dict")
  (cd "$work" && "$build/tests/fuzz/fuzz_$t" "${dict[@]}" -max_total_time="$seconds" -timeout=10 \
     -rss_limit_mb=2048 -max_len=8192 -print_final_stats=1 -artifact_prefix="$findings/" \
     corpus >"$log" 2>&1) || rc=$?
  local took=$(($(date +%s) - start))
  local execs last cov ft units status=ok
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  last=$(grep -E '^#[0-9]+' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' <<<"$last" | grep -o '[0-9]*' || true)
  ft=$(grep -o 'ft: [0-9]*' <<<"$last" | grep -o '[0-9]*' || true)
  units=$(grep -o 'corp: [0-9]*' <<<"$last" | grep -o '[0-9]*' || true)
  if ((rc != 0)) || grep -qE 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:|SUMMARY: ' "$log"; then
    status="FAIL (rc $rc)"
    {
      echo "fuzz: $t failed; log $log; inputs in $findings:"
      grep -E 'ERROR:|runtime error:|SUMMARY:|fuzz invariant|Test unit written' "$log" | head -10
    } >"$build/run/$t.failed"
  fi
  printf '| %-16s | %6s | %10s | %5s | %5s | %6s | %s |\n' "$t" "$took" "${execs:-?}" \
    "${cov:-?}" "${ft:-?}" "${units:-?}" "$status" >"$build/run/$t.row"
}
mkdir -p "$build/run"
running=0
for t in "${targets[@]}"; do
  rm -f "$build/run/$t.row" "$build/run/$t.failed"
  run_target "$t" &
  running=$((running + 1))
  if ((running >= par)); then
    wait -n || true
    running=$((running - 1))
  fi
done
wait || true
fail=0
rows=()
for t in "${targets[@]}"; do
  if [ -f "$build/run/$t.failed" ]; then
    cat "$build/run/$t.failed"
    fail=1
  fi
  if [ -f "$build/run/$t.row" ]; then
    rows+=("$(cat "$build/run/$t.row")")
  else
    rows+=("$(printf '| %-16s | %6s | %10s | %5s | %5s | %6s | %s |' "$t" ? ? ? ? ? "FAIL (no result)")")
    fail=1
  fi
done
echo
echo "| target           | time s |      execs |  cov  |  ft   | corpus | result |"
echo "|------------------|--------|------------|-------|-------|--------|--------|"
printf '%s\n' "${rows[@]}"
echo "fuzz: total $(($(date +%s) - t0)) s"
exit $fail
