# SPDX-License-Identifier: MIT
"""`hil run` on the balancing robot with the unchanged balance_pid binary, in virtual time (the
scenarios' default) on the in-process engine."""
import csv
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
import tomllib
import unittest

import pcapng
from hil_harness import HIL, SRC

SCENARIOS = os.path.join(SRC, "scenarios")


def hil_run(scenario, out, *extra, timeout=60):
    return subprocess.run([HIL, "--log-level", "warn", "run", os.path.join(SCENARIOS, scenario), "--out", out, *extra],
                          capture_output=True, text=True, timeout=timeout)


def read_trace(out):
    with open(os.path.join(out, "trace.csv")) as f:
        return list(csv.DictReader(f))


class BalanceRobotTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-run-test-")
        self.out = os.path.join(self.tmp.name, "run")

    def tearDown(self):
        self.tmp.cleanup()

    def test_default_scenario_passes_with_the_reference_controller(self):
        r = hil_run("balance_robot.toml", self.out)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn("result: PASS", r.stdout)
        with open(os.path.join(self.out, "summary.json")) as f:
            summary = json.load(f)
        self.assertTrue(summary["passed"])
        self.assertIsNone(summary["metrics"]["time_to_fall_s"])
        self.assertLessEqual(summary["metrics"]["max_abs_tilt_after_settle_deg"], 5.0)
        self.assertEqual([a["passed"] for a in summary["assertions"]], [True, True])
        self.assertEqual(summary["controller"]["exit_code"], 0)   # it stopped its motors and exited
        self.assertEqual(summary["time_mode"], "virtual")
        self.assertEqual(summary["engine"], "in-process")
        self.assertIn("stopped by the bridge at the end of the run (SIGINT at 10", summary["controller"]["how"])
        rows = read_trace(self.out)
        self.assertEqual(rows[0]["t_s"], "0.000000")
        self.assertAlmostEqual(float(rows[0]["y.tilt_deg"]), 3.0, places=6)
        self.assertGreaterEqual(len(rows), 995)                   # 100 Hz for 10 s
        self.assertAlmostEqual(float(rows[-1]["t_s"]), 10.0, delta=0.02)
        tilts = [abs(float(r["y.tilt_deg"])) for r in rows if float(r["t_s"]) >= 2.0]
        self.assertLessEqual(max(tilts), 5.0)
        with open(os.path.join(self.out, "scenario.toml"), "rb") as f:
            resolved = tomllib.load(f)
        self.assertEqual(resolved["plant"]["params"]["com_height_m"], 0.213)  # a default, filled in
        self.assertEqual(resolved["device"][0]["options"]["regulation_kp"], 0.5)
        with open(os.path.join(self.out, "events.jsonl")) as f:
            events = [json.loads(line) for line in f]
        self.assertFalse([e for e in events if e["kind"] == "fell"])

    @unittest.skipUnless(shutil.which("tshark"), "tshark not installed")
    def test_bus_pcap_shows_transfers_to_the_md25_and_the_mpu(self):
        r = hil_run("balance_robot.toml", self.out, "--", "balance_pid", "--duration", "1")
        self.assertIn(r.returncode, (0, 1), r.stderr)
        out = subprocess.run(["tshark", "-r", os.path.join(self.out, "bus.pcapng"), "-T", "fields", "-e", "i2c.addr"],
                             capture_output=True, text=True, timeout=60).stdout.split()
        self.assertGreater(out.count("0x58"), 50)
        self.assertGreater(out.count("0x68"), 50)

    def test_published_pid_loses_the_emulated_robot_and_the_run_says_so(self):
        r = hil_run("balance_robot_published_pid.toml", self.out)
        self.assertEqual(r.returncode, 1, r.stdout)
        self.assertIn("FELL at t =", r.stdout)
        with open(os.path.join(self.out, "summary.json")) as f:
            summary = json.load(f)
        self.assertFalse(summary["passed"])
        self.assertLess(summary["metrics"]["time_to_fall_s"], 3.0)
        self.assertEqual(summary["events"]["fell"], 1)

    def test_a_diverging_linear_plant_fails_on_its_assertions_not_on_a_crash_at_exit(self):
        # The thesis's linear model has no floor: its state grows to 1e17 and beyond. The
        # controller must still exit cleanly (the in-process engine's last steps at exit once used
        # a thread-local integrator the C++ runtime had already destroyed: SIGABRT or SIGSEGV, and
        # the assertions were never evaluated).
        for _ in range(3):
            shutil.rmtree(self.out, ignore_errors=True)
            r = hil_run("balance_robot_linear_thesis.toml", self.out)
            with open(os.path.join(self.out, "summary.json")) as f:
                summary = json.load(f)
            self.assertEqual(summary["controller"]["exit_code"], 0, summary["controller"])
            self.assertEqual(summary["verdict"]["how"], "assertion_failed", summary["verdict"])
            self.assertEqual(r.returncode, 1)

    def test_fopid_runs_to_completion_and_records_its_result(self):
        r = hil_run("balance_robot_fopid.toml", self.out)
        self.assertIn(r.returncode, (0, 1), r.stderr)
        with open(os.path.join(self.out, "summary.json")) as f:
            summary = json.load(f)
        self.assertEqual(summary["controller"]["command"][-1], "fopid")
        self.assertEqual(summary["controller"]["exit_code"], 0)
        self.assertAlmostEqual(summary["engine_time_s"], 10.0, delta=0.05)
        self.assertEqual(summary["passed"], r.returncode == 0)

    def test_an_interrupted_run_leaves_complete_parseable_files(self):
        # Ctrl-C needs a run that lasts: wall-clock time (nothing here depends on its timing). The
        # in-process engine writes its files from the controller's SIGINT.
        p = subprocess.Popen([HIL, "--log-level", "warn", "run", os.path.join(SCENARIOS, "balance_robot.toml"),
                              "--out", self.out, "--time", "wall"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
        # Wait until the trace has data, then interrupt as Ctrl-C would.
        deadline = time.monotonic() + 20
        trace = os.path.join(self.out, "trace.csv")
        while time.monotonic() < deadline and (not os.path.exists(trace) or os.path.getsize(trace) < 20000):
            time.sleep(0.05)
        p.send_signal(signal.SIGINT)
        stdout, _ = p.communicate(timeout=20)
        self.assertEqual(p.returncode, 130, stdout)
        self.assertIn("INTERRUPTED", stdout)
        with open(os.path.join(self.out, "summary.json")) as f:
            summary = json.load(f)
        self.assertTrue(summary["interrupted"])
        rows = read_trace(self.out)
        self.assertGreater(len(rows), 10)
        self.assertTrue(all(len(r) == len(rows[0]) and None not in r.values() for r in rows))  # no torn line
        with open(os.path.join(self.out, "events.jsonl")) as f:
            for line in f:
                json.loads(line)
        self.assertGreater(len(pcapng.records(os.path.join(self.out, "bus.pcapng"))), 10)  # whole blocks only

    def test_a_ctrl_c_that_also_ends_the_controller_is_an_interruption_not_a_fail(self):
        # The terminal's Ctrl-C goes to hil and, if it is still in hil's process group (just
        # started), to the controller, which may die of it before hil looks: the run was
        # interrupted (INTERRUPTED, exit 130, run again by a campaign), never a FAIL verdict for
        # "the controller was killed by SIGINT".
        for _ in range(3):
            shutil.rmtree(self.out, ignore_errors=True)
            p = subprocess.run([HIL, "--log-level", "warn", "run", os.path.join(SCENARIOS, "balance_robot.toml"),
                                "--out", self.out, "--", "sh", "-c", "kill -INT $PPID; kill -INT $$"],
                               capture_output=True, text=True, timeout=60)
            self.assertEqual(p.returncode, 130, p.stdout + p.stderr)
            with open(os.path.join(self.out, "summary.json")) as f:
                summary = json.load(f)
            self.assertEqual(summary["verdict"]["result"], "INTERRUPTED", summary["verdict"])
            self.assertTrue(summary["interrupted"])


if __name__ == "__main__":
    unittest.main()
