#!/bin/sh
# SPDX-License-Identifier: MIT
# The image's entrypoint (docker/Dockerfile): a hil command, or any program.
#   docker run IMAGE                                  hil run balance_robot (the default rig)
#   docker run IMAGE run maglev --report              hil run SCENARIO ... (an installed scenario
#                                                      by name, or a file under a mounted volume)
#   docker run -p 5025:5025 IMAGE serve md25_bench --listen tcp:0.0.0.0:5025 --run-dir /runs/x
#   docker run -v $PWD:/work IMAGE campaign run /work/plan.toml
#   docker run -it IMAGE sh                           anything else runs as it is
# Run directories go to the working directory, /runs (a volume).
set -eu
case "${1:-}" in
  run | serve | exec | campaign | check | signals | types | report | margin | pcap | plant | \
    --version | --help | -h | --log-level)
    exec hil "$@"
    ;;
  "")
    exec hil run balance_robot
    ;;
  *)
    exec "$@"
    ;;
esac
