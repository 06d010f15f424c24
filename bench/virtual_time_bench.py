#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Virtual-time benchmark (issue #7): real-time factor (simulated s per wall s) of the rig
scenarios with their reference controllers, in-process and through `hil serve`, and the cost of
one emulated register read against one real ioctl on /dev/null measured in the same run.

Usage: bench/virtual_time_bench.py [BUILD_DIR] [--repeat N]"""
import json
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.dirname(HERE)
args = [a for a in sys.argv[1:] if not a.startswith("--")]
BUILD = os.path.abspath(args[0]) if args else os.path.join(SRC, "build")
REPEAT = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 5
HIL = os.path.join(BUILD, "bin", "hil")


def run(scenario, *extra):
    with tempfile.TemporaryDirectory(prefix="hil-bench-") as tmp:
        r = subprocess.run([HIL, "--log-level", "warn", "run", scenario, "--out", tmp, *extra],
                           capture_output=True, text=True, timeout=600)
        with open(os.path.join(tmp, "summary.json")) as f:
            return json.load(f), r


def rtf(name, scenario, engine, target):
    values = []
    for _ in range(REPEAT):
        s, r = run(scenario, "--engine", engine)
        if not s.get("passed"):
            print(f"  warning: {name} did not pass: {r.stdout[-300:]}")
        values.append(s["real_time_factor"])
    med = statistics.median(values)
    print(f"{name:34s} {engine:10s} RTF median {med:7.0f}x  (min {min(values):.0f}, max {max(values):.0f}; "
          f"{1000.0 / med:.2f} ms wall per simulated s)  target >= {target}x: {'met' if med >= target else 'NOT met'}")


def register_read(label, scenario, *extra, program="register_read_bench", first="register read"):
    _, r = run(scenario, "--bus-timing", "off", *extra, "--", os.path.join(BUILD, "bin", program))
    line = [l for l in r.stdout.splitlines() if l.startswith("ratio")]
    reg = [l for l in r.stdout.splitlines() if l.startswith(first)]
    sysc = [l for l in r.stdout.splitlines() if l.startswith("ioctl")]
    print(f"{label:46s} {reg[0].split(':')[-1].split(' median')[0].strip():>8s}  ioctl {sysc[0].split()[-2]} ns  "
          f"{line[0].split(':')[1].strip()}x")


def main():
    scen = lambda n: os.path.join(SRC, "scenarios", n)
    print(f"== real-time factor, {REPEAT} runs each (wall time of the whole hil run, process start included)")
    rtf("balance_robot (10 s, 50 Hz)", scen("balance_robot.toml"), "in-process", 200)
    rtf("balance_robot (10 s, 50 Hz)", scen("balance_robot.toml"), "served", 20)
    if os.path.exists(scen("maglev.toml")):
        rtf("maglev (1.6 s, 500 Hz)", scen("maglev.toml"), "in-process", 50)
        rtf("maglev (1.6 s, 500 Hz)", scen("maglev.toml"), "served", 20)
    rtf("double_pendulum (20 s, 200 Hz)", scen("double_pendulum.toml"), "in-process", 50)
    print("\n== one emulated register read vs one ioctl(/dev/null), same run (target <= 1.0x in-process)")
    with tempfile.TemporaryDirectory() as tmp:
        text = open(scen("md25_bench.toml")).read()
        fixed = os.path.join(tmp, "fixed.toml")
        open(fixed, "w").write(text.replace('mode = "wall"', 'mode = "virtual"\ncpu_time = "fixed"', 1))
        measured = os.path.join(tmp, "measured.toml")
        open(measured, "w").write(text.replace('mode = "wall"', 'mode = "virtual"\ncpu_time = "measured"', 1))
        register_read("in-process, wall clock", scen("md25_bench.toml"), "--engine", "in-process")
        register_read("in-process, virtual, fixed cost per call", fixed, "--engine", "in-process")
        register_read("in-process, virtual, measured CPU (2 clock reads)", measured, "--engine", "in-process")
        register_read("served (unix socket), wall clock", scen("md25_bench.toml"), "--engine", "served")
    print("\n== one comedi_data_read of the emulated PCI-6221 vs one ioctl(/dev/null), same run "
          "(target <= 1.0x in-process)")
    comedi = dict(program="comedi_read_bench", first="comedi_data_read")
    with tempfile.TemporaryDirectory() as tmp:
        fixed = os.path.join(tmp, "fixed.toml")
        open(fixed, "w").write(open(scen("daq_bench.toml")).read().replace(
            'mode = "wall"', 'mode = "virtual"\ncpu_time = "fixed"', 1))
        register_read("in-process, wall clock", scen("daq_bench.toml"), "--engine", "in-process", **comedi)
        register_read("in-process, virtual, fixed cost per call", fixed, "--engine", "in-process", **comedi)
        register_read("served (unix socket), wall clock", scen("daq_bench.toml"), "--engine", "served", **comedi)


if __name__ == "__main__":
    main()
