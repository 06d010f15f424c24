#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""The live view's cost (docs/see-a-run.md "Live view"): wall-clock runs of the robot scenario
on the served engine, in four arms interleaved so all see the same machine:
  without    no live view
  listening  --live, no viewer
  clock      --live and a viewer (Foxglove's client, tests/integration/live_client.js) subscribed
             to /events only: it gets the run's clock 10 times a second and (almost) no data
  every      --live and a viewer subscribed to every topic
each at two run lengths (--short, --long); and beside them the floor: bench/live_floor.c, a
server that only makes the sends any Foxglove WebSocket server must make to show this run (the
same number of messages of the same size, 10 sends a second, a Time frame each) to the same
client, with no engine behind it: its own CPU per second of sending. The engine process's CPU time (summary.json
`emulator_cpu_s`; the live view is in that process), median per arm and length, gives each arm's
cost as a fixed part per run (the intercept) and a part per second of run (the slope), and the
headline: what the live view with a viewer on every topic adds to a run of the long length.
Target: at most 5 %.

Usage: bench/live_bench.py [BUILD_DIR] [--rounds N] [--short S] [--long S]
       (default 3 rounds, 3 s and 10 s)"""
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
ROUNDS = int(opts.get("--rounds", 3))
SHORT = float(opts.get("--short", 3))
LONG = float(opts.get("--long", 10))
HIL = os.path.join(BUILD, "bin", "hil")
MODULES = os.path.join(BUILD, "web", "node_modules")
CLIENT = os.path.join(SRC, "tests", "integration", "live_client.js")
ROBOT = os.path.join(SRC, "scenarios", "balance_robot.toml")
ARMS = ["without", "listening", "clock", "every"]
FLOOR = os.path.join(BUILD, "bin", "live_floor")


def summary(out):
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def run(tmp, arm, duration, i):
    """One run of `arm`: (engine CPU seconds, messages the viewer received, their payload bytes,
    the topics they came on)."""
    out = os.path.join(tmp, f"{arm}-{duration:g}-{i}")
    base = [HIL, "--log-level", "warn", "run", ROBOT, "--time", "wall", "--set",
            f"run.duration_s={duration}", "--out", out]
    if arm in ("without", "listening"):
        extra = ["--engine", "served"] if arm == "without" else ["--live", "127.0.0.1:0"]
        r = subprocess.run(base + extra, capture_output=True, text=True, timeout=300)
        if r.returncode != 0:
            sys.exit(f"hil run ({arm}) failed (exit {r.returncode}):\n{r.stderr[-2000:]}")
        return summary(out)["emulator_cpu_s"], 0, 0, 0
    err_path = out + ".stderr"
    with open(err_path, "w") as err:
        p = subprocess.Popen(base + ["--live", "127.0.0.1:0", "--live-wait", "30"],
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
        topics = ["--topics", "/events"] if arm == "clock" else []
        v = subprocess.run(["node", CLIENT, url, *topics], capture_output=True, text=True,
                           timeout=300, env={**os.environ, "HIL_NODE_MODULES": MODULES})
        if p.wait(timeout=300) != 0 or v.returncode != 0:
            sys.exit(f"live run failed:\n{open(err_path).read()[-2000:]}\n{v.stderr[-2000:]}")
    seen = json.loads(v.stdout)
    s = summary(out)
    if s["live"]["messages_dropped"] != 0:
        sys.exit(f"the viewer dropped messages: {s['live']}")
    if len(seen["times"]) < duration * 5:
        sys.exit(f"the viewer got {len(seen['times'])} clock readings in {duration:g} s")
    got = [m for m in seen["messages"].values() if m]
    return (s["emulator_cpu_s"], sum(len(m) for m in got),
            sum(len(x["data"].encode()) for m in got for x in m), len(got))


def floor(duration, messages_per_s, payload, channels):
    """live_floor's CPU per second of sending (ms) to Foxglove's client."""
    p = subprocess.Popen([FLOOR, f"{duration:g}", "--messages-per-s", str(round(messages_per_s)),
                          "--payload", str(payload), "--channels", str(round(channels))],
                         stdout=subprocess.PIPE, text=True)
    m = re.match(r"live view on (ws://\S+)", p.stdout.readline())
    if m is None:
        p.kill()
        sys.exit("live_floor did not print its address")
    v = subprocess.run(["node", CLIENT, m.group(1)], capture_output=True, text=True, timeout=300,
                       env={**os.environ, "HIL_NODE_MODULES": MODULES})
    out = p.communicate(timeout=60)[0]
    f = re.search(r"floor: ([0-9.]+) ms CPU per second", out)
    if p.returncode != 0 or v.returncode != 0 or f is None:
        sys.exit(f"live_floor failed:\n{out}\n{v.stderr[-2000:]}")
    return float(f.group(1))


def main():
    print(f"live bench: {ROUNDS} rounds of wall-clock robot runs of {SHORT:g} s and {LONG:g} s, "
          f"served engine, arms {', '.join(ARMS)} interleaved")
    cpu = {(a, d): [] for a in ARMS for d in (SHORT, LONG)}
    seen = []
    with tempfile.TemporaryDirectory(prefix="hil-live-bench-") as tmp:
        for i in range(ROUNDS):
            for d in (SHORT, LONG):
                for a in ARMS:
                    c, n, size, topics = run(tmp, a, d, i)
                    cpu[(a, d)].append(c)
                    if a == "every" and d == LONG:
                        seen.append((n, size, topics))
            print(f"  round {i + 1}/{ROUNDS} done", file=sys.stderr)
    med = {k: statistics.median(v) for k, v in cpu.items()}
    slope = {a: (med[(a, LONG)] - med[(a, SHORT)]) / (LONG - SHORT) for a in ARMS}
    fixed = {a: med[(a, SHORT)] - slope[a] * SHORT for a in ARMS}
    w = "without"
    print(f"engine CPU without the live view: {slope[w] * 1e3:.2f} ms per second of run, "
          f"{fixed[w] * 1e3:.1f} ms per run")
    for a in ARMS[1:]:
        added = med[(a, LONG)] / med[(w, LONG)] - 1
        print(f"  {a:9s} adds {(slope[a] - slope[w]) * 1e3:+.2f} ms per second "
              f"({(slope[a] / slope[w] - 1) * 100:+.1f} %) and {(fixed[a] - fixed[w]) * 1e3:+.1f} ms "
              f"per run; to a {LONG:g} s run {added * 100:+.1f} %")
    cost = med[("every", LONG)] / med[(w, LONG)] - 1
    on, off = cpu[("every", LONG)], cpu[(w, LONG)]
    # The machine's speed drifts by several per cent between runs: with overlapping ranges the
    # difference is not measured, whichever way the medians fall.
    overlap = min(on) <= max(off)
    verdict = ("not measured: the two arms' ranges overlap; run more --rounds" if overlap
               else "met" if cost <= 0.05 else "NOT met")
    print(f"engine CPU per {LONG:g} s run (median, range): live {med[('every', LONG)] * 1e3:.1f} ms "
          f"({min(on) * 1e3:.1f}-{max(on) * 1e3:.1f}), without {med[(w, LONG)] * 1e3:.1f} ms "
          f"({min(off) * 1e3:.1f}-{max(off) * 1e3:.1f}) -> the live view adds {cost * 100:.1f} %  "
          f"target <= 5 %: {verdict}")
    n = statistics.median(x[0] for x in seen)
    size = round(statistics.median(x[1] / x[0] for x in seen))
    topics = statistics.median(x[2] for x in seen)
    print(f"messages the viewer received per {LONG:g} s run (median): {n:.0f}, {size} bytes each "
          f"on average, on {topics:g} topics")
    floors = [floor(LONG, n / LONG, size, topics) for _ in range(ROUNDS)]
    f = statistics.median(floors)
    print(f"the floor (bench/live_floor.c, the same sends to the same client, no engine): "
          f"{f:.2f} ms per second ({min(floors):.2f}-{max(floors):.2f}), "
          f"{f / (slope[w] * 1e3) * 100:.1f} % of the engine's CPU per second without the view; "
          f"the live view with a viewer on every topic: {(slope['every'] - slope[w]) * 1e3:.2f} ms "
          f"per second")


if __name__ == "__main__":
    main()
