#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The price of the seccomp bridge (docs/seccomp.md "Cost"): the same register-read loop served by
# the preload (seccomp_bench, dynamic) and by the seccomp bridge (seccomp_bench_static), against
# one `hil serve` with bus timing off, beside a socketpair round trip measured in the same run;
# and the filter's overhead on system calls it does not trap (getpid, a pipe write+read), with
# the filter (under hil exec) against without (the same static program run bare); then the same
# two calls inside one process before and after a filter is installed (seccomp_filter_bench):
# no filter, an allow-all filter, the least filter that tests read/write's fd, and hil's own two.
# Usage: bench/run_seccomp_bench.sh [BUILD_DIR] [N]
set -euo pipefail
HERE=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-$HERE/build}
N=${2:-20000}
TMP=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$TMP"' EXIT
"$BUILD/bin/hil" --log-level warn serve "$HERE/scenarios/md25_bench.toml" --listen "unix:$TMP/s.sock" --bus-timing off --time wall ${HIL_SERVE_EXTRA:-} &
for _ in $(seq 500); do [[ -S $TMP/s.sock ]] && break; sleep 0.01; done
bare=$("$BUILD/bin/seccomp_bench_static" "$N" --no-device)
preload=$("$BUILD/bin/hil" exec --bridge preload --connect "unix:$TMP/s.sock" -- "$BUILD/bin/seccomp_bench" "$N")
seccomp=$("$BUILD/bin/hil" exec --connect "unix:$TMP/s.sock" -- "$BUILD/bin/seccomp_bench_static" "$N")
echo "bare (no filter):      $bare"
echo "preload:               $preload"
echo "seccomp (under filter): $seccomp"
get() { sed -E "s/.*$1=([-0-9.]+).*/\\1/" <<<"$2"; }
awk -v s="$(get transfer "$seccomp")" -v p="$(get transfer "$preload")" -v sp="$(get socketpair "$seccomp")" \
    -v g1="$(get getpid "$seccomp")" -v g0="$(get getpid "$bare")" \
    -v q1="$(get pipe "$seccomp")" -v q0="$(get pipe "$bare")" 'BEGIN {
  printf "register read: seccomp %.1f us, preload %.1f us, socketpair round trip %.1f us\n", s, p, sp
  printf "seccomp / preload per transfer: %.2f; seccomp / socketpair: %.1f\n", s / p, s / sp
  printf "untrapped calls with / without the filter: getpid %.2f, pipe write+read %.2f\n", g1 / g0, q1 / q0
}'
"$BUILD/bin/seccomp_filter_bench" "${ROUNDS:-7}"
