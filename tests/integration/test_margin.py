# SPDX-License-Identifier: MIT
"""`hil margin delay` (docs/faults.md "Delay margin"): the measured delay margin of an unchanged
controller matches the discrete loop's PM/wc prediction, on either side of the plant; the maglev's
is found in few runs; bad input and a loop unstable without delay are reported as such. Where the
scenario declares its controller's linear model ([controller_model]) hil prints the prediction
beside the measurement: the integrator's within 2 %, maglev_posicast's within 5 % in its linear
range; a broken model fails at load naming the key."""
import json
import math
import os
import subprocess
import tempfile
import unittest

from hil_harness import BIN, HIL, SRC

INTEGRATOR = os.path.join(os.path.dirname(__file__), "scenarios", "margin_integrator.toml")
MAGLEV = os.path.join(SRC, "scenarios", "maglev.toml")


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
                # The scenario declares u = -20 y at 1 ms: hil's own prediction from that model and
                # the linearised plant is the closed form, and the measurement is within 2 % of it
                # (or one resolution step).
                p = r["prediction"]
                self.assertTrue(p["available"], p)
                self.assertAlmostEqual(p["margin_ms"], dm * 1e3, delta=1e-3)
                self.assertAlmostEqual(p["wc_radps"], wc, delta=1e-6)
                self.assertAlmostEqual(p["phase_margin_deg"], math.degrees(math.pi / 2 - wc * 1e-3 / 2), delta=1e-6)
                self.assertLessEqual(abs(r["margin_ms"] - p["margin_ms"]), max(0.02 * p["margin_ms"], 0.1), p)
                self.assertAlmostEqual(p["relative_error"], (r["margin_ms"] - p["margin_ms"]) / p["margin_ms"])
                self.assertAlmostEqual(p["eigenvalue_margin_ms"], p["margin_ms"], delta=0.01 * p["margin_ms"])

    def test_the_maglev_margin_is_found_to_0_1_ms_in_at_most_30_runs(self):
        r = self.measure(os.path.join(SRC, "scenarios", "maglev.toml"), "--at", "actuator")
        self.assertEqual(r["status"], "found")
        self.assertLessEqual(r["runs"], 30)
        self.assertLessEqual(r["bracket_ms"][1] - r["bracket_ms"][0], 0.1 + 1e-9)
        self.assertGreater(r["margin_ms"], 0.5)  # the shipped controller holds some delay
        unstable = [p for p in r["probes"] if not p["stable"]]
        self.assertTrue(any('"lost"' in p["why"] for p in unstable), unstable)
        # The shipped run's large reference steps (up to 3 V of sensor, 2.6 mm) saturate the coil and
        # leave the linear range: on the actuator side it holds less delay than the linear loop
        # (docs/faults.md "Delay margin").
        p = r["prediction"]
        self.assertTrue(p["available"], p)
        self.assertLess(r["margin_ms"], p["margin_ms"])

    def maglev_in_its_linear_range(self):
        """maglev.toml (its own 0.1 ms plant step: the DAQ converts and writes at its exact
        instants) with a 0.1 V reference step, 88 um of gap."""
        path = os.path.join(self.tmp.name, "maglev_linear.toml")
        with open(path, "w") as f:
            f.write('extends = "%s"\nname = "maglev_linear"\n'
                    '[run]\ncommand = ["maglev_posicast", "--steps", "0.1:0.1"]\n' % MAGLEV)
        return path

    def test_maglev_posicasts_prediction_matches_its_measured_margin_within_5_percent(self):
        scenario = self.maglev_in_its_linear_range()
        for at in ("actuator", "sensor"):
            with self.subTest(at=at):
                r = self.measure(scenario, "--at", at, "--resolution-ms", "0.02")
                self.assertEqual(r["status"], "found")
                p = r["prediction"]
                self.assertTrue(p["available"], p)
                self.assertEqual(p["actuator_path"], "Dev1.ao0 -> amplifier -> plant.coil_v")
                self.assertEqual(p["sensor_path"], "plant.gap_m -> sensor -> Dev1.ai0")
                self.assertAlmostEqual(p["actuator_gain"], 4.0, delta=1e-6)
                self.assertAlmostEqual(p["sensor_gain"], -1140.0, delta=1e-3)
                self.assertLess(p["closed_loop_spectral_radius"], 1.0)
                self.assertLess(abs(p["relative_error"]), 0.05, (r["margin_ms"], p))
                self.assertLess(abs(2 * math.pi * r["oscillation_hz"] - p["wc_radps"]) / p["wc_radps"], 0.05,
                                (r["oscillation_hz"], p["wc_radps"]))
                self.assertAlmostEqual(p["eigenvalue_margin_ms"], p["margin_ms"], delta=0.05 * p["margin_ms"])

    def test_the_prediction_is_printed_says_when_there_is_no_model_and_never_changes_the_measurement(self):
        out = os.path.join(self.tmp.name, "text")
        r = margin(INTEGRATOR, "--resolution-ms", "1", "--out", out)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertRegex(r.stdout, r"linear prediction: 78\.0385 ms \(phase margin 89\.43 deg at crossover "
                                   r"20\.000 rad/s .*\); measured [-+]\d+\.\d+ % from it")
        self.assertIn("a delay on either side", r.stdout)
        with open(os.path.join(out, "margin.json")) as f:
            with_model = json.load(f)
        # The same scenario without its [controller_model]: the same probes, no prediction.
        with open(INTEGRATOR) as f:
            text = f.read()
        bare = os.path.join(self.tmp.name, "margin_integrator_bare.toml")
        with open(bare, "w") as f:
            f.write(text[:text.index("[controller_model]")])
        out = os.path.join(self.tmp.name, "bare")
        r = margin(bare, "--resolution-ms", "1", "--out", out, "--", os.path.join(BIN, "margin_p_controller"),
                   "20", "1000")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn("linear prediction: none (the scenario declares no [controller_model]", r.stdout)
        with open(os.path.join(out, "margin.json")) as f:
            without = json.load(f)
        self.assertFalse(without["prediction"]["available"])
        self.assertEqual(without["margin_ms"], with_model["margin_ms"])
        self.assertEqual([(p["delay_ms"], p["stable"], p["why"]) for p in without["probes"]],
                         [(p["delay_ms"], p["stable"], p["why"]) for p in with_model["probes"]])
        # hil check shows the declared model.
        r = subprocess.run([HIL, "check", INTEGRATOR], capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("controller model", r.stdout)
        self.assertIn("Dev1.ao0 = -C(z) Dev1.ai0 every 1 ms; C(z) = num [20] / den [1]", r.stdout)

    def test_a_scenario_with_a_broken_model_fails_at_load_naming_the_key(self):
        for body, key, message in (("den = [0.0, 1.0]", "den", "den[0]"),
                                   ("num = [20.0, inf]", "num", "entry 1 is inf, not a finite number"),
                                   ("input = \"Dev1.ai3\"", "input", "is not a device input a wire feeds")):
            with self.subTest(key=key):
                path = os.path.join(self.tmp.name, "broken_%s.toml" % key)
                with open(path, "w") as f:
                    f.write('extends = "%s"\n[controller_model]\n%s\n' % (INTEGRATOR, body))
                for cmd in ([HIL, "check", path], [HIL, "margin", "delay", path, "--out", self.tmp.name + "/b"]):
                    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
                    self.assertEqual(r.returncode, 2 if cmd[1] == "margin" else r.returncode, r.stderr)
                    self.assertNotEqual(r.returncode, 0)
                    self.assertRegex(r.stderr, r"broken_%s\.toml:3:\d+: key 'controller_model\.%s'" % (key, key))
                    self.assertIn(message, r.stderr)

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
