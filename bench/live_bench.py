#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""The live view's cost (docs/see-a-run.md "Live view"): N wall-clock runs of the robot scenario
on the served engine with `--live` and a viewer (Foxglove's client, tests/integration/
live_client.js) subscribed to every topic, and N without the live view, interleaved so both see
the same machine; the ratio of the engine process's median CPU time (summary.json
`emulator_cpu_s`; the live view's thread is in that process). Target: the live view adds at
most 5 %.

Usage: bench/live_bench.py [BUILD_DIR] [--runs N] [--duration S]   (default 5 runs of 5 s)"""
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.dirname(HERE)
argv = sys.argv[1:]
opts = {argv[i]: argv[i + 1] for i in range(len(argv) - 1) if argv[i].startswith("--")}
plain = [a for i, a in enumerate(argv) if not a.startswith("--") and (i == 0 or not argv[i - 1].startswith("--"))]
BUILD = os.path.abspath(plain[0]) if plain else os.path.join(SRC, "build")
RUNS = int(opts.get("--runs", 5))
DURATION = float(opts.get("--duration", 5))
HIL = os.path.join(BUILD, "bin", "hil")
MODULES = os.path.join(BUILD, "web", "node_modules")
CLIENT = os.path.join(SRC, "tests", "integration", "live_client.js")
ROBOT = os.path.join(SRC, "scenarios", "balance_robot.toml")
BASE = ["--log-level", "warn", "run", ROBOT, "--time", "wall", "--set", f"run.duration_s={DURATION}"]


def summary(out):
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def without(tmp, i):
    out = os.path.join(tmp, f"plain-{i}")
    r = subprocess.run([HIL, *BASE, "--out", out, "--engine", "served"], capture_output=True,
                       text=True, timeout=120)
    if r.returncode != 0:
        sys.exit(f"hil run failed (exit {r.returncode}):\n{r.stderr[-2000:]}")
    return summary(out)["emulator_cpu_s"], 0


def with_live(tmp, i):
    out = os.path.join(tmp, f"live-{i}")
    err_path = out + ".stderr"
    with open(err_path, "w") as err:
        p = subprocess.Popen([HIL, *BASE, "--out", out, "--live", "127.0.0.1:0", "--live-wait", "30"],
                             stdout=subprocess.DEVNULL, stderr=err)
        url = None
        deadline = time.monotonic() + 30
        while url is None and time.monotonic() < deadline and p.poll() is None:
            with open(err_path) as f:
                m = re.search(r"live view on (ws://\S+)", f.read())
            url = m.group(1) if m else None
            time.sleep(0.02)
        if url is None:
            p.kill()
            sys.exit("hil run did not print its live address:\n" + open(err_path).read())
        v = subprocess.run(["node", CLIENT, url], capture_output=True, text=True, timeout=120,
                           env={**os.environ, "HIL_NODE_MODULES": MODULES})
        if p.wait(timeout=120) != 0 or v.returncode != 0:
            sys.exit(f"live run failed:\n{open(err_path).read()[-2000:]}\n{v.stderr[-2000:]}")
    seen = json.loads(v.stdout)
    s = summary(out)
    if s["live"]["messages_dropped"] != 0:
        sys.exit(f"the viewer dropped messages: {s['live']}")
    return s["emulator_cpu_s"], sum(len(m) for m in seen["messages"].values())


def main():
    print(f"live bench: {RUNS} wall-clock runs each of {DURATION:g} s of the robot, served engine, "
          "with --live and a viewer on every topic, and without, interleaved")
    on, off = [], []
    with tempfile.TemporaryDirectory(prefix="hil-live-bench-") as tmp:
        for i in range(RUNS):
            off.append(without(tmp, i))
            on.append(with_live(tmp, i))
    c_on, c_off = statistics.median(x[0] for x in on), statistics.median(x[0] for x in off)
    cost = c_on / c_off - 1
    print(f"engine CPU per run (median): live {c_on * 1e3:.1f} ms, without {c_off * 1e3:.1f} ms -> "
          f"the live view adds {cost * 100:.1f} %  target <= 5 %: {'met' if cost <= 0.05 else 'NOT met'}")
    print(f"messages the viewer received per run (median): {statistics.median(x[1] for x in on):.0f}")


if __name__ == "__main__":
    main()
