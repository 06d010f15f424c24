#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Runs bench/daqmx_bench against `hil serve scenarios/daq_bench.toml`, with the server's
# poll-after-reply on (the default, 50 µs) and off. Usage: [BUILD_DIR].
set -euo pipefail
HERE=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-$HERE/build}
TMP=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$TMP"' EXIT
"$BUILD/bin/hil" --log-level warn serve "$HERE/scenarios/daq_bench.toml" --listen "unix:$TMP/poll.sock" &
"$BUILD/bin/hil" --log-level warn serve "$HERE/scenarios/daq_bench.toml" --listen "unix:$TMP/sleep.sock" \
  --poll-after-reply-us 0 &
for s in poll sleep; do
  for _ in $(seq 500); do [[ -S $TMP/$s.sock ]] && break; sleep 0.01; done
done
echo "-- server polls 50 us after each reply (default)"
"$BUILD/bin/hil" exec --connect "unix:$TMP/poll.sock" -- "$BUILD/bin/daqmx_bench"
echo "-- server sleeps in epoll right after each reply (--poll-after-reply-us 0)"
"$BUILD/bin/hil" exec --connect "unix:$TMP/sleep.sock" -- "$BUILD/bin/daqmx_bench"
