#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Campaign executor benchmark (docs/campaigns.md "Performance"): N runs of the 10 s robot
scenario (balance_robot.toml, balance_pid, a new seed each) with `hil campaign run --jobs 1` and
`--jobs 2`, measured side by side in this run, and their throughput ratio (beside what this
machine charges for a process start and a page fault, alone and two at once: bench/
machine_bench.c); the per-run fixed cost
(the intercept at zero simulated time of the wall time per run of 2.5 s and 10 s runs: process
starts, scenario load, the controller's start-up to its first transfer, teardown); the executor's
peak memory for N/10 and N runs.

Usage: bench/campaign_bench.py [BUILD_DIR] [--runs N]   (default 1000)"""
import os
import re
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.dirname(HERE)
args = [a for i, a in enumerate(sys.argv[1:]) if not a.startswith("--") and sys.argv[i] != "--runs"]
BUILD = os.path.abspath(args[0]) if args else os.path.join(SRC, "build")
RUNS = int(sys.argv[sys.argv.index("--runs") + 1]) if "--runs" in sys.argv else 1000
HIL = os.path.join(BUILD, "bin", "hil")
ROBOT = os.path.join(SRC, "scenarios", "balance_robot.toml")


def campaign(tmp, name, n, jobs, duration_s=10.0):
    plan = os.path.join(tmp, name + ".toml")
    with open(plan, "w") as f:
        f.write('[campaign]\nname = "%s"\nscenario = "%s"\nseed = 1\nset = { "run.duration_s" = %r }\n'
                '[monte_carlo]\nn = %d\n' % (name, ROBOT, duration_s, n))
    out = os.path.join(tmp, name)
    t = time.monotonic()
    r = subprocess.run([HIL, "campaign", "run", plan, "--out", out, "--jobs", str(jobs)],
                       capture_output=True, text=True, timeout=3600)
    wall = time.monotonic() - t
    if r.returncode != 0 or "%d/%d done" % (n, n) not in r.stderr:
        sys.exit("campaign %s failed (exit %d):\n%s" % (name, r.returncode, r.stderr[-2000:]))
    rss = int(re.search(r"executor peak memory (\d+) kB", r.stderr).group(1))
    passed = int(re.findall(r"· (\d+) pass", r.stderr)[-1])
    return wall, rss, passed


def main():
    print(f"campaign bench: {RUNS} runs of the 10 s robot scenario, {os.cpu_count()} CPUs")
    # What this machine charges for the process starts and page faults a run is made of (its
    # "two at once" ratios bound the --jobs 2 / --jobs 1 ratio below).
    machine = os.path.join(BUILD, "bin", "machine_bench")
    if os.path.exists(machine):
        print(subprocess.run([machine], capture_output=True, text=True, timeout=600).stdout, end="")
    with tempfile.TemporaryDirectory(prefix="hil-campaign-bench-") as tmp:
        t1, rss1, p1 = campaign(tmp, "jobs1", RUNS, 1)
        t2, rss2, p2 = campaign(tmp, "jobs2", RUNS, 2)
        print(f"--jobs 1: {t1:6.2f} s  {RUNS / t1:6.1f} runs/s  ({p1} of {RUNS} passed)")
        print(f"--jobs 2: {t2:6.2f} s  {RUNS / t2:6.1f} runs/s  ({p2} of {RUNS} passed)")
        ratio = t1 / t2
        print(f"throughput --jobs 2 / --jobs 1: {ratio:.2f}x  target >= 1.8x: {'met' if ratio >= 1.8 else 'NOT met'}")

        n = max(20, RUNS // 4)
        short_s, long_s = 2.5, 10.0
        ts, _, _ = campaign(tmp, "short", n, 1, short_s)
        tl, _, _ = campaign(tmp, "long", n, 1, long_s)
        per_short, per_long = ts / n, tl / n
        slope = (per_long - per_short) / (long_s - short_s)
        fixed = per_short - slope * short_s
        print(f"per run, --jobs 1: {per_short * 1e3:.2f} ms at {short_s} s, {per_long * 1e3:.2f} ms at {long_s} s "
              f"-> {slope * 1e3:.2f} ms per simulated s, fixed cost {fixed * 1e3:.2f} ms  "
              f"target <= 10 ms: {'met' if fixed <= 0.010 else 'NOT met'}")

        small = max(10, RUNS // 10)
        _, rss_small, _ = campaign(tmp, "small", small, 2)
        print(f"executor peak memory: {rss_small} kB for {small} runs, {rss2} kB for {RUNS} runs "
              f"({rss2 / rss_small:.2f}x for {RUNS / small:.0f}x the runs)  "
              f"constant (within 10 %): {'met' if rss2 <= 1.1 * rss_small else 'NOT met'}")


if __name__ == "__main__":
    main()
