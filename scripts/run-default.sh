#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The main job on the built-in default rig: installs what is missing, builds, and runs the
# unchanged balance_pid controller against the emulated balancing robot
# (scenarios/balance_robot.toml, 10 s), writing a run directory under runs/ with its report.html
# (printed last: open it in any browser, offline). Safe to run twice.
# Extra arguments go to `hil run` (e.g. --out DIR, or -- balance_pid --controller fopid).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
echo "build: configuring and building (build/)"
scripts/build.sh build >/dev/null
echo "run: scenarios/balance_robot.toml with the unchanged build/bin/balance_pid (10 s of virtual time; --time wall for the wall clock)"
exec build/bin/hil --log-level warn run scenarios/balance_robot.toml --report "$@"
