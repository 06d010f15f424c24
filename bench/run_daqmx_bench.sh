#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Runs bench/daqmx_bench against `hil serve scenarios/daq_bench.toml`. Usage: [BUILD_DIR].
set -euo pipefail
HERE=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-$HERE/build}
TMP=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$TMP"' EXIT
"$BUILD/bin/hil" --log-level warn serve "$HERE/scenarios/daq_bench.toml" --listen "unix:$TMP/daq.sock" &
for _ in $(seq 500); do [[ -S $TMP/daq.sock ]] && break; sleep 0.01; done
"$BUILD/bin/hil" exec --connect "unix:$TMP/daq.sock" -- "$BUILD/bin/daqmx_bench"
