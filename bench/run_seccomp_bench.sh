#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The price of the seccomp bridge: the same register-read loop served by the preload
# (seccomp_bench, dynamic) and by the seccomp bridge (seccomp_bench_static), against one
# `hil serve` with bus timing off, each with its own in-process baseline; then the ratio of the
# two transfer times. Usage: bench/run_seccomp_bench.sh [BUILD_DIR] [N]
set -euo pipefail
HERE=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-$HERE/build}
N=${2:-20000}
TMP=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$TMP"' EXIT
"$BUILD/bin/hil" --log-level warn serve "$HERE/scenarios/md25_bench.toml" --listen "unix:$TMP/s.sock" --bus-timing off &
for _ in $(seq 500); do [[ -S $TMP/s.sock ]] && break; sleep 0.01; done
preload=$("$BUILD/bin/hil" exec --bridge preload --connect "unix:$TMP/s.sock" -- "$BUILD/bin/seccomp_bench" "$N")
seccomp=$("$BUILD/bin/hil" exec --connect "unix:$TMP/s.sock" -- "$BUILD/bin/seccomp_bench_static" "$N")
echo "preload: $preload"
echo "seccomp: $seccomp"
us() { sed -E 's/.* transfers, ([0-9.]+) us each.*/\1/' <<<"$1"; }
awk -v a="$(us "$preload")" -v b="$(us "$seccomp")" 'BEGIN { printf "seccomp / preload per transfer: %.2f\n", b / a }'
