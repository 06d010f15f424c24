# SPDX-License-Identifier: MIT
"""End to end, unchanged binaries, virtual time: `hil run scenarios/maglev.toml` with the
default maglev_posicast holds the ball through three Posicast steps; `scenarios/maglev_thesis.toml`
(the published difference equation) loses it, and the run says so."""
import csv
import json
import os
import re
import subprocess
import tempfile
import unittest

from hil_harness import BIN, HIL, SRC

SCENARIOS = os.path.join(SRC, "scenarios")
LIB = os.path.join(os.path.dirname(BIN), "lib")
# The reference steps in sensor volts (5 V at the 8 mm equilibrium): (time, from, to, end of window).
STEPS = [(0.1, 5.0, 6.0, 0.6), (0.6, 6.0, 7.0, 1.1), (1.1, 7.0, 4.0, 1.6)]


def hil_run(scenario, out, *extra):
    return subprocess.run([HIL, "--log-level", "warn", "run", scenario, "--out", out, *extra],
                          capture_output=True, text=True, timeout=120)


def events(out):
    with open(os.path.join(out, "events.jsonl")) as f:
        return [json.loads(line) for line in f]


class MaglevTest(unittest.TestCase):
    def test_default_variant_tracks_three_steps_without_overshoot_and_keeps_the_ball(self):
        with tempfile.TemporaryDirectory(prefix="hil-maglev-") as tmp:
            out = os.path.join(tmp, "run")
            r = hil_run(os.path.join(SCENARIOS, "maglev.toml"), out)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            with open(os.path.join(out, "summary.json")) as f:
                summary = json.load(f)
            self.assertTrue(summary["passed"])
            self.assertEqual(len(summary["assertions"]), 4)
            self.assertTrue(all(a["passed"] for a in summary["assertions"]), summary["assertions"])
            self.assertEqual(summary["time_mode"], "virtual")
            self.assertEqual([e for e in events(out) if e["kind"] == "lost"], [])
            self.assertIn("0 late", r.stdout)
            with open(os.path.join(out, "trace.csv")) as f:
                rows = [(float(row["t_s"]), float(row["sensor.volts"])) for row in csv.DictReader(f)]
        # Checked here from trace.csv, independently of the recorder: for each step, overshoot
        # <= 5 % of the step and within 2 % of the target from 0.15 s after the step on.
        self.assertGreaterEqual(len(rows), 1600)
        self.assertAlmostEqual(rows[0][1], 5.0, places=9)  # at rest at the equilibrium
        for t0, a, b, t1 in STEPS:
            size = b - a
            window = [(t, v) for t, v in rows if t0 <= t <= t1 + 1e-9]
            overshoot = max((v - b) / size for _, v in window)
            self.assertLessEqual(overshoot, 0.05, f"step {a} -> {b} V at {t0} s overshoots {overshoot:.3%}")
            settled = [v for t, v in window if t >= t0 + 0.15]
            self.assertTrue(all(abs(v - b) <= 0.02 * abs(size) for v in settled),
                            f"step {a} -> {b} V at {t0} s not within 2 % by {t0 + 0.15} s")
            reached = [t for t, v in window if abs(v - b) <= 0.02 * abs(size)]
            self.assertTrue(reached and reached[0] - t0 > 0.02)  # it is a real response, not a jump

    def test_published_difference_equation_loses_the_ball_within_a_second_of_the_first_step(self):
        with tempfile.TemporaryDirectory(prefix="hil-maglev-") as tmp:
            out = os.path.join(tmp, "run")
            r = hil_run(os.path.join(SCENARIOS, "maglev_thesis.toml"), out)
            self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
            self.assertIn("result: FAIL", r.stdout)
            lost = [e for e in events(out) if e["kind"] == "lost"]
            self.assertTrue(lost, "no lost event")
            self.assertGreater(lost[0]["t"], 0.1)
            self.assertLessEqual(lost[0]["t"], 1.1)
            with open(os.path.join(out, "summary.json")) as f:
                summary = json.load(f)
            self.assertFalse(summary["passed"])
            self.assertEqual(summary["events"]["lost"], len(lost))
            never_lost = summary["assertions"][0]
            self.assertFalse(never_lost["passed"])
            self.assertIn('"lost" at t =', never_lost["detail"])
            self.assertIn("FAIL  the ball is never lost", r.stdout)

    def test_too_slow_a_loop_says_sampling_period_too_short_and_switches_the_coil_off(self):
        # 1 ms charged per bridge call: three calls per sample cannot keep a 2 ms clock.
        with tempfile.TemporaryDirectory(prefix="hil-maglev-") as tmp:
            with open(os.path.join(SCENARIOS, "maglev.toml")) as f:
                text = f.read()
            scenario = os.path.join(tmp, "slow.toml")
            with open(scenario, "w") as f:
                f.write(text.replace("call_cost_us = 2.0", "call_cost_us = 1000.0"))
            out = os.path.join(tmp, "run")
            r = hil_run(scenario, out)
            self.assertIn("sampling period too short", r.stderr)
            with open(os.path.join(out, "summary.json")) as f:
                summary = json.load(f)
            self.assertEqual(summary["controller"]["exit_code"], 3)
            with open(os.path.join(out, "trace.csv")) as f:
                last = list(csv.DictReader(f))[-1]
            self.assertEqual(float(last["Dev1.ao0"]), 0.0)   # the safe stop: coil off
            self.assertEqual(float(last["amplifier.coil_v"]), 0.0)

    def test_the_program_discretises_the_published_design_like_the_thesis(self):
        # The bilinear transform of the improper K(s) at T = 2 ms, computed by the controller,
        # is the published difference equation (β3 … β0 to 0.1 %; α exactly).
        r = subprocess.run([os.path.join(BIN, "maglev_posicast"), "--print-coefficients"], capture_output=True,
                           text=True, env=dict(os.environ, LD_LIBRARY_PATH=LIB), timeout=30)
        self.assertEqual(r.returncode, 0, r.stderr)
        rows = {}
        for line in r.stdout.splitlines():
            name, rest = line.split(":", 1)
            rows[name] = [float(x) for x in re.findall(r"-?\d+\.\d+|(?<=\[)1(?=,)", rest)]
        thesis, ours = rows["thesis"], rows["bilinear of the improper K(s)"]
        for t, o in zip(thesis, ours):
            self.assertAlmostEqual(o, t, delta=1e-3 * abs(t))

    def test_linearize_prints_the_plants_poles(self):
        r = subprocess.run([HIL, "plant", "linearize", "maglev"], capture_output=True, text=True, timeout=30)
        self.assertEqual(r.returncode, 0, r.stderr)
        j = json.loads(r.stdout)
        self.assertEqual(j["states"], ["gap_m", "gap_rate_mps", "current_a"])
        poles = sorted(re for re, im in j["eigenvalues"])
        for got, want in zip(poles, [-58.0, -49.5, 49.5]):
            self.assertAlmostEqual(got, want, delta=0.1)


if __name__ == "__main__":
    unittest.main()
