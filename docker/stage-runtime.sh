#!/bin/sh
# SPDX-License-Identifier: MIT
# Lays out the runtime image's files under ROOT, from a configured and built BUILD_DIR: the
# runtime component of `cmake --install` (hil, the preload, libnidaqmx.so.1, the reference
# controllers, scenarios, examples, docs; no static libraries or headers) at ROOT/usr, stripped,
# and the entrypoint at ROOT/usr/local/bin/hil-entrypoint. docker/Dockerfile's build stage runs
# it and its runtime stage copies ROOT; tests/integration/test_docker.py runs it into a temporary
# directory and checks what the runtime stage would hold. Usage: stage-runtime.sh BUILD_DIR ROOT
set -eu
BUILD=$1
ROOT=$2
HERE=$(cd "$(dirname "$0")" && pwd)
cmake --install "$BUILD" --prefix "$ROOT/usr" --strip --component runtime >/dev/null
install -D -m 0755 "$HERE/entrypoint.sh" "$ROOT/usr/local/bin/hil-entrypoint"
