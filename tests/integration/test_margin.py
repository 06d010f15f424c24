# SPDX-License-Identifier: MIT
"""`hil margin delay` (docs/faults.md "Delay margin"): the measured delay margin of an unchanged
controller matches the discrete loop's PM/wc prediction, on either side of the plant; the maglev's
is found in few runs; bad input and a loop unstable without delay are reported as such."""
import json
import math
import os
import subprocess
import tempfile
import unittest

from hil_harness import BIN, HIL, SRC

INTEGRATOR = os.path.join(os.path.dirname(__file__), "scenarios", "margin_integrator.toml")


def margin(*args, timeout=300):
    return subprocess.run([HIL, "margin", "delay", *args], capture_output=True, text=True, timeout=timeout)


def predicted(k, t):
    """Delay margin and crossover of the loop K T/(z - 1) (an integrator behind a zero-order hold,
    u = -K y sampled every T): |L| = 1 at wc = (2/T) asin(K T/2), phase margin pi/2 - wc T/2."""
    wc = 2.0 / t * math.asin(k * t / 2.0)
    return (math.pi / 2.0 - wc * t / 2.0) / wc, wc


class MarginTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-margin-")

    def tearDown(self):
        self.tmp.cleanup()

    def measure(self, *args):
        out = os.path.join(self.tmp.name, "m%d" % len(os.listdir(self.tmp.name)))
        r = margin(*args, "--out", out, "--json")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        result = json.loads(r.stdout)
        with open(os.path.join(out, "margin.json")) as f:
            self.assertEqual(json.load(f), result)
        self.assertIn("probe 1: actuator" if "--at" not in args or "actuator" in args else "probe 1: sensor",
                      r.stderr)  # progress, one line per probe
        return result

    def test_the_measured_margin_matches_the_discrete_loops_prediction_on_either_side(self):
        dm, wc = predicted(20.0, 1e-3)  # 78.04 ms, 20.0 rad/s
        for at, signal in (("actuator", "plant.u"), ("sensor", "plant.y")):
            with self.subTest(at=at):
                r = self.measure(INTEGRATOR, "--at", at, "--resolution-ms", "0.1")
                self.assertEqual(r["status"], "found")
                self.assertEqual(r["signal"], signal)
                lo, hi = r["bracket_ms"]
                self.assertLessEqual(hi - lo, 0.1 + 1e-9)
                # Within 2 % (the emulator adds at most the DAQ's sampling offsets, ~0.2 ms).
                self.assertLess(abs(r["margin_ms"] / 1e3 - dm) / dm, 0.02, (r["margin_ms"], dm * 1e3))
                self.assertLess(abs(2 * math.pi * r["oscillation_hz"] - wc) / wc, 0.02, r["oscillation_hz"])
                self.assertLessEqual(r["runs"], 30)
                stable = {p["delay_ms"]: p["stable"] for p in r["probes"]}
                self.assertTrue(stable[lo])
                self.assertFalse(stable[hi])

    def test_the_maglev_margin_is_found_to_0_1_ms_in_at_most_30_runs(self):
        r = self.measure(os.path.join(SRC, "scenarios", "maglev.toml"), "--at", "actuator")
        self.assertEqual(r["status"], "found")
        self.assertLessEqual(r["runs"], 30)
        self.assertLessEqual(r["bracket_ms"][1] - r["bracket_ms"][0], 0.1 + 1e-9)
        self.assertGreater(r["margin_ms"], 0.5)  # the shipped controller holds some delay
        unstable = [p for p in r["probes"] if not p["stable"]]
        self.assertTrue(any('"lost"' in p["why"] for p in unstable), unstable)

    def test_an_unknown_signal_names_the_choices_and_a_loop_unstable_without_delay_says_so(self):
        r = margin(INTEGRATOR, "--signal", "plant.x", "--out", os.path.join(self.tmp.name, "bad"))
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn('"plant.x" is not a wired plant signal', r.stderr)
        self.assertIn("plant.u", r.stderr)
        # Positive feedback (K < 0): x = e^(t/2), unstable at any delay (below the AO's 10 V
        # within the 4 s run).
        out = os.path.join(self.tmp.name, "unstable")
        r = margin(INTEGRATOR, "--out", out, "--", os.path.join(BIN, "margin_p_controller"), "-0.5",
                   "1000")
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        self.assertIn("unstable without any added delay", r.stderr)
        with open(os.path.join(out, "margin.json")) as f:
            self.assertEqual(json.load(f)["status"], "unstable_at_zero")


if __name__ == "__main__":
    unittest.main()
