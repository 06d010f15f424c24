#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""report.html's cost (docs/see-a-run.md "Performance"):
- `hil report` of the 10 s robot run, N times (median), against the run itself in the same
  bench (target: at most 1 s);
- the report of a 300 s robot run opened in Debian's headless Chromium (playwright-core from the
  build tree): first contentful paint, median of M loads, against the first paint of a one-line
  page in the same browser (target: within 2 s).

Usage: bench/report_bench.py [BUILD_DIR] [--runs N] [--loads M]   (defaults 10, 5)"""
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.dirname(HERE)
argv = sys.argv[1:]


def option(name, default):
    return int(argv[argv.index(name) + 1]) if name in argv else default


positional = [a for i, a in enumerate(argv) if not a.startswith("--") and (i == 0 or not argv[i - 1].startswith("--"))]
BUILD = os.path.abspath(positional[0]) if positional else os.path.join(SRC, "build")
RUNS, LOADS = option("--runs", 10), option("--loads", 5)
HIL = os.path.join(BUILD, "bin", "hil")
MODULES = os.path.join(BUILD, "web", "node_modules")
CHECK = os.path.join(SRC, "tests", "integration", "report_check.js")
ROBOT = os.path.join(SRC, "scenarios", "balance_robot.toml")


def timed(args):
    t = time.monotonic()
    r = subprocess.run(args, capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        sys.exit(f"{' '.join(args)} failed (exit {r.returncode}):\n{r.stderr[-2000:]}")
    return time.monotonic() - t


def first_paint(html, png):
    r = subprocess.run(["node", CHECK, MODULES, html, png], capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        sys.exit(f"report_check.js failed:\n{r.stderr[-2000:]}")
    seen = json.loads(r.stdout)
    if seen["console_errors"] or seen["page_errors"]:
        sys.exit(f"{html}: errors in the page: {seen['console_errors'] + seen['page_errors']}")
    return seen["first_paint_ms"]


def main():
    with tempfile.TemporaryDirectory(prefix="hil-report-bench-") as tmp:
        run10 = os.path.join(tmp, "robot10")
        runs = [timed([HIL, "--log-level", "error", "run", ROBOT, "--out", f"{run10}-{i}"])
                for i in range(RUNS)]
        reports = [timed([HIL, "report", f"{run10}-{i}"]) for i in range(RUNS)]
        w_run, w_report = statistics.median(runs), statistics.median(reports)
        print(f"hil report of a 10 s robot run: {w_report * 1e3:.1f} ms (median of {RUNS}); the run "
              f"itself {w_run * 1e3:.1f} ms -> ratio {w_report / w_run:.2f}; target <= 1 s: "
              f"{'met' if w_report <= 1.0 else 'NOT met'}")
        run300 = os.path.join(tmp, "robot300")
        timed([HIL, "--log-level", "error", "run", ROBOT, "--out", run300, "--set", "run.duration_s=300"])
        w_report300 = timed([HIL, "report", run300])
        html = os.path.join(run300, "report.html")
        blank = os.path.join(tmp, "blank.html")
        with open(blank, "w") as f:
            f.write("<!DOCTYPE html><title>b</title><p>one line</p>"
                    "<script>window.hilReport={ready:true,plots:[],errors:[]}</script>"
                    "<div id=verdict>-</div>")
        paints = [first_paint(html, os.path.join(tmp, "p.png")) for _ in range(LOADS)]
        base = [first_paint(blank, os.path.join(tmp, "b.png")) for _ in range(LOADS)]
        p, b = statistics.median(paints), statistics.median(base)
        print(f"300 s robot run: report.html {os.path.getsize(html) / 1e6:.1f} MB written in "
              f"{w_report300 * 1e3:.0f} ms; first paint in headless Chromium {p:.0f} ms (median of "
              f"{LOADS}), a one-line page {b:.0f} ms -> ratio {p / b:.1f}; target <= 2 s: "
              f"{'met' if p <= 2000 else 'NOT met'}")


if __name__ == "__main__":
    main()
