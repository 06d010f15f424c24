# SPDX-License-Identifier: MIT
# The emulator and a controller in two containers, talking over the compose network as a
# Raspberry Pi would talk to a workstation (docs/docker.md):
#   docker compose -f docker/compose.yaml up --build --abort-on-container-exit --exit-code-from emulator
# The emulator serves the balancing robot in wall-clock time for 10 s and writes the run and its
# verdict to the runs volume (/runs/robot/summary.json); its exit code is the verdict's. The
# token TCP clients need is in the same volume (/runs/token). The
# controller container runs the unchanged reference controller through hil exec, which waits
# for the emulator to listen. (tests/integration/test_docker.py runs these two commands over
# loopback.)
services:
  emulator:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: hil-bridge
    command: ["serve", "balance_robot", "--time", "wall", "--listen", "tcp:0.0.0.0:5025",
              "--token-file", "/runs/token", "--run-dir", "/runs/robot", "--force"]
    volumes:
      - runs:/runs
    expose:
      - "5025"
  controller:
    image: hil-bridge
    depends_on:
      - emulator
    # The emulator's token (made in the shared volume at its first start, mode 0600, readable by
    # the same user here): TCP clients must give it (docs/serve.md).
    environment:
      HIL_TOKEN_FILE: /runs/token
    volumes:
      - runs:/runs
    command: ["exec", "--wait", "30", "--connect", "tcp:emulator:5025", "--",
              "/usr/libexec/hil-bridge/balance_pid"]
volumes:
  runs:
