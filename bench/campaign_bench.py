#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Campaign executor benchmark (docs/campaigns.md "Performance"): N runs of the 10 s robot
scenario (balance_robot.toml, balance_pid, a new seed each) with `hil campaign run --jobs 1` and
`--jobs 2`, measured side by side in this run (interleaved rounds, so that the machine's drift
cancels), and their throughput ratio (beside what this machine charges for a process start and a
page fault, alone and two at once: bench/machine_bench.c); the per-run fixed cost (the intercept
at zero simulated time of the wall time per run of 2.5 s and 10 s runs, also interleaved: process
starts, scenario load, the controller's start-up to its first transfer, teardown); the peak
memory of the executor and of its workers for N/10 and N runs.

Usage: bench/campaign_bench.py [BUILD_DIR] [--runs N] [--rounds R]   (default 1000 and 4)"""
import os
import re
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.dirname(HERE)


def option(name, default):
    return int(sys.argv[sys.argv.index(name) + 1]) if name in sys.argv else default


args = [a for i, a in enumerate(sys.argv[1:]) if not a.startswith("--") and sys.argv[i] not in ("--runs", "--rounds")]
BUILD = os.path.abspath(args[0]) if args else os.path.join(SRC, "build")
RUNS = option("--runs", 1000)
ROUNDS = max(1, option("--rounds", 4))
HIL = os.path.join(BUILD, "bin", "hil")
ROBOT = os.path.join(SRC, "scenarios", "balance_robot.toml")


def campaign(tmp, name, n, jobs, duration_s=10.0, seed=1):
    """Wall time, executor and worker peak memory (kB), and passes of one campaign of n runs."""
    plan = os.path.join(tmp, name + ".toml")
    with open(plan, "w") as f:
        f.write('[campaign]\nname = "%s"\nscenario = "%s"\nseed = %d\nset = { "run.duration_s" = %r }\n'
                '[monte_carlo]\nn = %d\n' % (name, ROBOT, seed, duration_s, n))
    out = os.path.join(tmp, name)
    t = time.monotonic()
    r = subprocess.run([HIL, "campaign", "run", plan, "--out", out, "--jobs", str(jobs)],
                       capture_output=True, text=True, timeout=3600)
    wall = time.monotonic() - t
    if r.returncode != 0 or "%d/%d done" % (n, n) not in r.stderr:
        sys.exit("campaign %s failed (exit %d):\n%s" % (name, r.returncode, r.stderr[-2000:]))
    m = re.search(r"executor peak memory (\d+) kB, its workers' (\d+) kB", r.stderr)
    if not m:
        sys.exit("campaign %s: no peak memory line in:\n%s" % (name, r.stderr[-2000:]))
    passed = int(re.findall(r"· (\d+) pass", r.stderr)[-1])
    subprocess.run(["rm", "-rf", out], check=True)
    return wall, int(m.group(1)), int(m.group(2)), passed


def split(total, parts):
    return [total // parts + (1 if k < total % parts else 0) for k in range(parts)]


def main():
    print(f"campaign bench: {RUNS} runs of the 10 s robot scenario, {os.cpu_count()} CPUs, "
          f"{ROUNDS} interleaved rounds")
    # What this machine charges for the process starts and page faults a run is made of (its
    # "two at once" ratios bound the --jobs 2 / --jobs 1 ratio below).
    machine = os.path.join(BUILD, "bin", "machine_bench")
    if os.path.exists(machine):
        print(subprocess.run([machine], capture_output=True, text=True, timeout=600).stdout, end="")
    with tempfile.TemporaryDirectory(prefix="hil-campaign-bench-") as tmp:
        t = {1: 0.0, 2: 0.0}
        passed = {1: 0, 2: 0}
        rounds = []
        for k, n in enumerate(split(RUNS, ROUNDS)):
            this = {}
            for jobs in ((1, 2) if k % 2 == 0 else (2, 1)):  # the order alternates: drift cancels
                wall, _, _, p = campaign(tmp, "jobs%d-%d" % (jobs, k), n, jobs, seed=1 + k)
                this[jobs] = wall
                t[jobs] += wall
                passed[jobs] += p
            rounds.append(this[1] / this[2])
        print(f"--jobs 1: {t[1]:6.2f} s  {RUNS / t[1]:6.1f} runs/s  ({passed[1]} of {RUNS} passed)")
        print(f"--jobs 2: {t[2]:6.2f} s  {RUNS / t[2]:6.1f} runs/s  ({passed[2]} of {RUNS} passed)")
        ratio = t[1] / t[2]
        print(f"throughput --jobs 2 / --jobs 1: {ratio:.2f}x (rounds {min(rounds):.2f}-{max(rounds):.2f}x)  "
              f"target >= 1.8x: {'met' if ratio >= 1.8 else 'NOT met'}")

        short_s, long_s = 2.5, 10.0
        per = {short_s: 0.0, long_s: 0.0}
        fixed_rounds = []
        each = split(max(20 * ROUNDS, RUNS // 4), ROUNDS)
        for k, n in enumerate(each):
            this = {}
            for d in ((short_s, long_s) if k % 2 == 0 else (long_s, short_s)):
                wall, _, _, _ = campaign(tmp, "d%g-%d" % (d, k), n, 1, d, seed=100 + k)
                this[d] = wall / n
                per[d] += wall / n / len(each)
            s = (this[long_s] - this[short_s]) / (long_s - short_s)
            fixed_rounds.append(this[short_s] - s * short_s)
        slope = (per[long_s] - per[short_s]) / (long_s - short_s)
        fixed = per[short_s] - slope * short_s
        print(f"per run, --jobs 1: {per[short_s] * 1e3:.2f} ms at {short_s} s, {per[long_s] * 1e3:.2f} ms at {long_s} s "
              f"-> {slope * 1e3:.2f} ms per simulated s, fixed cost {fixed * 1e3:.2f} ms "
              f"(rounds {min(fixed_rounds) * 1e3:.2f}-{max(fixed_rounds) * 1e3:.2f} ms)  "
              f"target <= 10 ms: {'met' if fixed <= 0.010 else 'NOT met'}")

        small = max(10, RUNS // 10)
        _, rss_small, worker_small, _ = campaign(tmp, "small", small, 2)
        _, rss_all, worker_all, _ = campaign(tmp, "all", RUNS, 2)
        ok = rss_all <= 1.1 * rss_small and worker_all <= 1.1 * worker_small
        print(f"peak memory, executor / each worker: {rss_small} / {worker_small} kB for {small} runs, "
              f"{rss_all} / {worker_all} kB for {RUNS} runs ({rss_all / rss_small:.2f}x / "
              f"{worker_all / worker_small:.2f}x for {RUNS / small:.0f}x the runs)  "
              f"constant (within 10 %): {'met' if ok else 'NOT met'}")


if __name__ == "__main__":
    main()
