# SPDX-License-Identifier: MIT
"""Virtual time and the in-process engine (docs/virtual-time.md): exact clocks for an unchanged
libc program, determinism (hash equality of run directories, in-process = served), cpu_scale,
the one-thread rule, and the wall-clock pacing report."""
import hashlib
import json
import os
import re
import statistics
import struct
import subprocess
import tempfile
import unittest

import pcapng
from hil_harness import BIN, HIL, SRC

SCENARIOS = os.path.join(SRC, "scenarios")
EPOCH_S = 1767225600  # the default [time] epoch_utc, 2026-01-01T00:00:00Z


def bench_scenario(tmp, time_lines, duration_s=3.0):
    """scenarios/md25_bench.toml with its [time] table replaced and a [run] duration."""
    with open(os.path.join(SCENARIOS, "md25_bench.toml")) as f:
        text = f.read()
    text = re.sub(r'\[time\]\nmode = "wall"\n', "[time]\n" + time_lines + "\n", text, count=1)
    # The probes behind these scenarios measure time and never touch the bus.
    text = text.replace("[plant]", f"[run]\nduration_s = {duration_s}\nrequire_device_use = false\n\n[plant]", 1)
    path = os.path.join(tmp, "scenario.toml")
    with open(path, "w") as f:
        f.write(text)
    return path


def hil_run(scenario, out, *args, timeout=120):
    return subprocess.run([HIL, "--log-level", "warn", "run", scenario, "--out", out, *args],
                          capture_output=True, text=True, timeout=timeout)


def digests(out):
    result = {}
    for name in ("trace.csv", "bus.pcapng", "events.jsonl"):
        with open(os.path.join(out, name), "rb") as f:
            result[name] = hashlib.sha256(f.read()).hexdigest()
    return result


def pcap_times_ns(path):
    """Record timestamps of the run's bus.pcapng."""
    return [r["t_ns"] for r in pcapng.records(path)]


class VirtualClockTest(unittest.TestCase):
    """vtime_probe checks every interposed call to the nanosecond (see its header)."""

    def run_probe(self, time_lines, cost_ns, engine):
        with tempfile.TemporaryDirectory(prefix="hil-vt-") as tmp:
            scenario = bench_scenario(tmp, time_lines)
            r = hil_run(scenario, os.path.join(tmp, "run"), "--engine", engine, "--",
                        os.path.join(BIN, "vtime_probe"), "--cost-ns", str(cost_ns), "--duration-s", "3",
                        "--epoch-s", str(EPOCH_S))
            self.assertIn("0 failure(s)", r.stdout, r.stdout + r.stderr)
            self.assertGreaterEqual(r.stdout.count("\nok "), 50, r.stdout)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            # Reading a CPU-time clock (check 7) is named once as host-dependent.
            self.assertEqual(r.stderr.count("reads a CPU-time clock, which stays real"), 1, r.stderr)
            with open(os.path.join(tmp, "run", "summary.json")) as f:
                summary = json.load(f)
            self.assertEqual(summary["time_mode"], "virtual")
            self.assertEqual(summary["engine_time_s"], 3.0)
            self.assertEqual(summary["controller"]["exit_code"], 0)
            self.assertIn("stopped by the bridge at the end of the run (SIGINT at 3", summary["controller"]["how"])

    def test_clocks_sleeps_waits_and_timerfds_are_exact_in_process(self):
        self.run_probe('mode = "virtual"\ncpu_time = "fixed"\ncall_cost_us = 0.0', 0, "in-process")

    def test_a_fixed_cost_per_call_is_charged_exactly_and_scaled(self):
        # 1.5 µs per call × cpu_scale 2 = 3000 ns per bridge call.
        self.run_probe('mode = "virtual"\ncpu_time = "fixed"\ncall_cost_us = 1.5\ncpu_scale = 2.0', 3000, "in-process")

    def test_the_same_clock_through_hil_serve(self):
        self.run_probe('mode = "virtual"\ncpu_time = "fixed"\ncall_cost_us = 1.5', 1500, "served")

    def test_a_second_thread_sleeps_in_virtual_time(self):
        # The main thread reads the clock, a second thread sleeps 1 ms, the main thread joins it:
        # the join returns when the sleep ends on the run's clock (test_threads.py has more).
        with tempfile.TemporaryDirectory(prefix="hil-vt-") as tmp:
            scenario = bench_scenario(tmp, 'mode = "virtual"\ncpu_time = "fixed"')
            r = hil_run(scenario, os.path.join(tmp, "run"), "--", os.path.join(BIN, "vtime_probe"), "--second-thread")
            self.assertEqual(r.returncode, 1, r.stdout + r.stderr)  # it ends at once: "ended_early"
            m = re.search(r"second thread slept; the join returned after (\d+) ns", r.stdout)
            self.assertIsNotNone(m, r.stdout + r.stderr)
            self.assertGreaterEqual(int(m.group(1)), 1_000_000)
            self.assertLessEqual(int(m.group(1)), 1_000_000 + 10 * 2_000)  # a few bridge calls of 2 µs


class CpuScaleTest(unittest.TestCase):
    def loop_period_ms(self, tmp, scale):
        scenario = bench_scenario(tmp, f'mode = "virtual"\ncpu_time = "measured"\ncpu_scale = {scale}')
        out = os.path.join(tmp, f"run-{scale}")
        r = hil_run(scenario, out, "--", os.path.join(BIN, "cpu_burner"), "--burn-us", "2000", "--loops", "40")
        self.assertIn("cpu_burner: 40 loops", r.stdout, r.stdout + r.stderr)
        times = pcap_times_ns(os.path.join(out, "bus.pcapng"))
        self.assertEqual(len(times), 40)
        return statistics.median(b - a for a, b in zip(times, times[1:])) / 1e6

    def test_cpu_scale_multiplies_the_controllers_cpu_time_in_its_loop_period(self):
        with tempfile.TemporaryDirectory(prefix="hil-vt-") as tmp:
            p1 = self.loop_period_ms(tmp, 1.0)
            p3 = self.loop_period_ms(tmp, 3.0)
        # period = cpu_scale × (2 ms burned + a few µs of its own) + the write's bus time
        # (START, address and 2 data bytes with ACKs, STOP at 100 kHz: 0.29 ms).
        per_unit = (p3 - p1) / 2.0
        self.assertAlmostEqual(per_unit, 2.0, delta=0.06, msg=f"p1 {p1:.4f} ms, p3 {p3:.4f} ms")
        self.assertAlmostEqual(p1 - per_unit, 0.29, delta=0.03, msg=f"p1 {p1:.4f} ms, p3 {p3:.4f} ms")


class DeterminismTest(unittest.TestCase):
    """Same scenario + seed → byte-identical trace.csv, bus.pcapng, events.jsonl, in-process twice
    and through `hil serve`."""

    def check(self, scenario):
        with tempfile.TemporaryDirectory(prefix="hil-vt-") as tmp:
            runs = [("in-process", "a"), ("in-process", "b"), ("served", "c")]
            hashes = []
            for engine, name in runs:
                out = os.path.join(tmp, name)
                r = hil_run(os.path.join(SCENARIOS, scenario), out, "--engine", engine)
                self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
                hashes.append(digests(out))
            self.assertEqual(hashes[0], hashes[1], "in-process runs differ")
            self.assertEqual(hashes[0], hashes[2], "in-process and served runs differ")
            with open(os.path.join(tmp, "a", "trace.csv")) as f:
                self.assertGreater(sum(1 for _ in f), 100)

    def test_balancing_robot_runs_are_identical(self):
        self.check("balance_robot.toml")

    def test_double_pendulum_runs_are_identical(self):
        self.check("double_pendulum.toml")

    def test_maglev_runs_are_identical(self):
        self.check("maglev.toml")


class WallPacingTest(unittest.TestCase):
    def test_a_wall_clock_run_reports_loop_periods_late_samples_and_the_timer_baseline(self):
        with tempfile.TemporaryDirectory(prefix="hil-vt-") as tmp:
            out = os.path.join(tmp, "run")
            r = hil_run(os.path.join(SCENARIOS, "balance_robot.toml"), out, "--time", "wall", "--",
                        "balance_pid", "--duration", "1.5")
            self.assertIn(r.returncode, (0, 1), r.stdout + r.stderr)
            with open(os.path.join(out, "summary.json")) as f:
                s = json.load(f)
        self.assertEqual(s["time_mode"], "wall")
        base = s["timer_baseline"]
        self.assertEqual(base["samples"], 200)
        self.assertEqual(base["period_us"], 1000)
        lat = base["wake_latency_us"]
        self.assertTrue(0 <= lat["min"] <= lat["p50"] <= lat["p99"] <= lat["max"], lat)
        p = s["pacing"]
        # balance_pid's loop opens with the MD25 read at 50 Hz: a 20 ms period.
        self.assertEqual(p["loop_request"], "I2C bus 1 address 0x58 register 0x00")
        self.assertGreater(p["loops"], 40)
        self.assertAlmostEqual(p["period_ms"]["p50"], 20.0, delta=2.0)
        self.assertGreaterEqual(p["late"], 0)
        self.assertIn("1.5 x the median", p["late_rule"])


if __name__ == "__main__":
    unittest.main()
