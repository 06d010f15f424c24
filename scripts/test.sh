#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Every test: installs what is missing, checks the formatting, builds, runs unit + integration
# tests (ctest), the unit
# tests again under ASan+UBSan (clang), the bridge runtime's threaded tests under TSan (clang),
# and each libFuzzer target for a bounded time.
# Usage: scripts/test.sh [--quick]   (--quick: skip the sanitizer build and fuzzing)
# Environment: HIL_FUZZ_SECONDS (default 20 per target: 9 targets, two at a time, keep the
# whole CI run under 30 min on the 2-core machine; measured 29 min 58 s with 25 on 2026-12-24).
set -euo pipefail
cd "$(dirname "$0")/.."
QUICK=0
[[ ${1:-} == --quick ]] && QUICK=1
scripts/setup.sh
# Everything the tests need is installed now: a skipped integration test is a failure.
export HIL_NO_SKIP=1

passed=0
failed=0
run_ctest() {  # DIR LABEL...
  local dir=$1
  shift
  local log
  log=$(mktemp)
  set +e
  ctest --test-dir "$dir" --output-on-failure -j"$(nproc)" "$@" 2>&1 | tee "$log" | grep -vE '^\s+(Start|[0-9]+/[0-9]+ Test) .*(Passed|$)' || true
  set -e
  local line
  line=$(grep -E '[0-9]+% tests passed, [0-9]+ tests? failed out of [0-9]+' "$log" | tail -1)
  rm -f "$log"
  if [[ -z $line ]]; then
    echo "test: ctest in $dir produced no summary" >&2
    failed=$((failed + 1))
    return
  fi
  local f t
  f=$(sed -E 's/.* ([0-9]+) tests? failed out of ([0-9]+).*/\1/' <<<"$line")
  t=$(sed -E 's/.* failed out of ([0-9]+).*/\1/' <<<"$line")
  passed=$((passed + t - f))
  failed=$((failed + f))
}

echo "== formatting (clang-format 14, .clang-format) =="
if scripts/check-format.sh; then passed=$((passed + 1)); else failed=$((failed + 1)); fi

echo "== build (release) =="
scripts/build.sh build
echo "== unit + integration tests =="
run_ctest build
echo "== static checks (clang-tidy 14, .clang-tidy) =="
if scripts/tidy.sh build; then passed=$((passed + 1)); else failed=$((failed + 1)); fi

if ((QUICK == 0)); then
  echo "== unit tests under ASan + UBSan (clang) =="
  CC=clang CXX=clang++ cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DHIL_SANITIZE=ON -DHIL_BENCH=OFF >/dev/null
  cmake --build build-asan -j"$(nproc)" --target protocol_test plants_test emulator_test bridge_test apps_test live_test
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 run_ctest build-asan -L unit

  echo "== the bridge runtime's threads and the live view's server under ThreadSanitizer (clang) =="
  CC=clang CXX=clang++ cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHIL_TSAN=ON -DHIL_BENCH=OFF >/dev/null
  cmake --build build-tsan -j"$(nproc)" --target bridge_threads_test_0 bridge_threads_test_1 exit_race_tsan live_test
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 run_ctest build-tsan -R '^(bridge_threads|live\.)'

  echo "== fuzzing (${HIL_FUZZ_SECONDS:-20} s per target, one per core) =="
  if scripts/fuzz.sh "${HIL_FUZZ_SECONDS:-20}"; then
    passed=$((passed + 2))
  else
    failed=$((failed + 1))
  fi
fi

echo
echo "summary: ${passed} passed, ${failed} failed"
((failed == 0))
