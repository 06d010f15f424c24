#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Runs the exit race (exit_race_tsan: the preload linked into the probe, under ThreadSanitizer)
# RUNS times in-process; each run must exit 0 (TSan halts with 66 on its first report) within
# 60 s and leave the engine's results. Usage: run_exit_race.sh BINARY SCENARIO [RUNS]
set -euo pipefail
bin=$1 scenario=$2 runs=${3:-20}
dir=$(mktemp -d /tmp/hil-exit-race-tsan-XXXXXX)
trap 'rm -rf "$dir"' EXIT
for i in $(seq "$runs"); do
  mkdir "$dir/$i"
  status=0
  HIL_SCENARIO=$scenario HIL_RUN_DIR=$dir/$i HIL_TIME=wall \
    TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1} timeout 60 "$bin" >"$dir/$i.log" 2>&1 || status=$?
  if ((status != 0)); then
    echo "run $i of $runs failed (exit status $status; 124: hung, 66: a TSan report):"
    cat "$dir/$i.log"
    exit 1
  fi
  [[ -s $dir/$i/engine.json ]] || { echo "run $i of $runs left no engine.json"; exit 1; }
done
echo "$runs runs: no report, no hang, every run's results written"
