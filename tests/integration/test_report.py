# SPDX-License-Identifier: MIT
"""report.html (`hil report`, `hil run --report`) opened in Debian's headless Chromium through
playwright-core (npm, installed in the build tree): no console or page error, no request at all
(the page is one file), the plots each rig's report is expected to draw, each with every trace
row as a data point, a screenshot that is not blank; the verdict on the page is summary.json's,
also for a failing run; markers, step windows, loop periods and bus statistics are the run's own
numbers; bad input is refused with the reason and leaves nothing behind."""
import json
import os
import re
import shutil
import subprocess
import tempfile
import unittest

from hil_harness import BIN, HIL, SRC

MODULES = os.path.join(BIN, "..", "web", "node_modules")
CHECK = os.path.join(os.path.dirname(os.path.abspath(__file__)), "report_check.js")
CHROMIUM = os.environ.get("HIL_CHROMIUM", "/usr/bin/chromium")
HAVE_BROWSER = (os.path.exists(CHROMIUM) and shutil.which("node") is not None
                and os.path.isdir(os.path.join(MODULES, "playwright-core")))


def scenario(name):
    return os.path.join(SRC, "scenarios", name)


def run(args, timeout=120):
    return subprocess.run([HIL, "--log-level", "warn", *args], capture_output=True, text=True,
                          timeout=timeout)


def embedded(html_path):
    """The JSON report.html embeds (the page draws nothing but this)."""
    with open(html_path, encoding="utf-8") as f:
        html = f.read()
    m = re.search(r'<script type="application/json" id="hil-data">(.*?)</script>', html, re.S)
    assert m, "no #hil-data in the report"
    return json.loads(m.group(1))


def trace_rows(run_dir):
    with open(os.path.join(run_dir, "trace.csv")) as f:
        return sum(1 for _ in f) - 1


def browse(html, screenshot, click=None):
    args = ["node", CHECK, MODULES, html, screenshot] + ([click] if click else [])
    p = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


class ReportTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="hil-report-")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def run_with_report(self, name, *extra):
        out = os.path.join(self.tmp, name.replace(".toml", ""))
        p = run(["run", scenario(name), "--out", out, "--report", *extra])
        html = os.path.join(out, "report.html")
        self.assertIn(f"report: {html}", p.stdout, p.stdout + p.stderr)
        self.assertTrue(os.path.isfile(html))
        return out, html, p

    def assert_viewed(self, seen, expected_titles, rows):
        self.assertEqual(seen["console_errors"], [])
        self.assertEqual(seen["page_errors"], [])
        self.assertEqual(seen["report"]["errors"], [])
        self.assertEqual(seen["requests"], [], "the report fetched something")
        titles = [p["title"] for p in seen["report"]["plots"]]
        for t in expected_titles:
            self.assertIn(t, titles)
        for p in seen["report"]["plots"]:
            if p["kind"] in ("plant", "step", "commands", "requested", "added"):
                self.assertEqual(p["points"], rows * p["series"], p["title"])
        self.assertGreaterEqual(seen["canvases"], len(expected_titles))
        self.assertGreater(seen["variance"]["variance"], 100.0, "the screenshot is blank")
        self.assertGreater(seen["variance"]["height"], 2000)

    @unittest.skipUnless(HAVE_BROWSER or os.environ.get("HIL_NO_SKIP") == "1",
                         "chromium, node or playwright-core missing")
    def test_default_robot_run(self):
        out, html, p = self.run_with_report("balance_robot.toml")
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        seen = browse(html, os.path.join(self.tmp, "robot.png"), click="x.yaw_rad")
        self.assert_viewed(seen, ["Tilt (deg)", "Wheel speeds (rad/s)", "Motor volts (V)",
                                  "IMU gyro (rad/s)", "IMU accel (m/s²)", "Loop period histogram",
                                  "Loop period over time", "x.yaw_rad"], trace_rows(out))
        self.assertTrue(seen["verdict"].startswith("PASS"), seen["verdict"])
        data = embedded(html)
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        # Every loop period of the run, as summary.json counts them.
        self.assertEqual(len(data["loop"]["period_ms"]), summary["pacing"]["loops"])
        self.assertEqual(sum(data["loop"]["late"]), summary["pacing"]["late"])
        self.assertEqual(seen["report"]["late"], summary["pacing"]["late"])
        # The tilt plot shows x.tilt_rad in degrees: 3° at t = 0.
        tilt = next(p for p in data["plots"] if p["title"] == "Tilt")
        column = tilt["series"][0]["column"]
        self.assertEqual(data["trace"]["columns"][column], "x.tilt_rad")
        self.assertAlmostEqual(data["trace"]["values"][column][0] * tilt["scale"], 3.0, places=7)  # 10 digits in trace.csv
        # No controller's-commands plot: the MD25's inputs come from the plant alone.
        self.assertNotIn("commands", [p["kind"] for p in data["plots"]])

    @unittest.skipUnless(HAVE_BROWSER or os.environ.get("HIL_NO_SKIP") == "1",
                         "chromium, node or playwright-core missing")
    def test_maglev_run(self):
        out, html, p = self.run_with_report("maglev.toml", "--plot", "y.force_n,x.gap_rate_mps")
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        seen = browse(html, os.path.join(self.tmp, "maglev.png"))
        self.assert_viewed(seen, ["Gap (mm)", "Coil volts (V)", "Coil current (A)",
                                  "Step response of sensor.volts", "Controller's commands",
                                  "y.force_n, x.gap_rate_mps"], trace_rows(out))
        data = embedded(html)
        step = next(p for p in data["plots"] if p["kind"] == "step")
        cols = data["trace"]["columns"]
        self.assertEqual(cols[step["series"][0]["column"]], "sensor.volts")
        # The reference is each step's target from its start: 5 V, then 6, 7 and 4 V.
        t = data["trace"]["values"][0]
        for at, want in ((0.05, 5.0), (0.1, 6.0), (0.59, 6.0), (0.6, 7.0), (1.1, 4.0), (1.6, 4.0)):
            i = min(range(len(t)), key=lambda k: abs(t[k] - at))
            self.assertEqual(step["reference"][i], want, at)
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        measured = [a for a in summary["assertions"] if "settling_s" in a]
        self.assertEqual([s["settling_s"] for s in step["steps"]],
                         [a["settling_s"] for a in measured])
        self.assertEqual([s["overshoot_pct"] for s in step["steps"]],
                         [a["overshoot_pct"] for a in measured])
        # The controller writes AO0 of the DAQ board; the amplifier drives the coil from it.
        commands = next(p for p in data["plots"] if p["kind"] == "commands")
        self.assertEqual([cols[s["column"]] for s in commands["series"]], ["Dev1.ao0"])
        self.assertEqual(data["bus"], [])  # the maglev's devices are on the DAQ board

    @unittest.skipUnless(HAVE_BROWSER or os.environ.get("HIL_NO_SKIP") == "1",
                         "chromium, node or playwright-core missing")
    def test_failing_run_reads_fail(self):
        out, html, p = self.run_with_report("balance_robot_published_pid.toml")
        self.assertEqual(p.returncode, 1, p.stdout + p.stderr)
        seen = browse(html, os.path.join(self.tmp, "fails.png"))
        self.assertTrue(seen["verdict"].startswith("FAIL"), seen["verdict"])
        self.assertEqual(seen["console_errors"], [])
        data = embedded(html)
        self.assertIn("fell", [e["kind"] for e in data["markers"]["events"]])

    def test_faults_markers_and_bus_statistics(self):
        out, html, p = self.run_with_report("balance_robot_faults.toml")
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        data = embedded(html)
        with open(os.path.join(out, "faults.jsonl")) as f:
            applied = [json.loads(line) for line in f]
        self.assertEqual(data["markers"]["fault_count"], len(applied))
        self.assertEqual([f["t"] for f in data["markers"]["fault_instants"]],
                         [f["t"] for f in applied])
        with open(os.path.join(out, "events.jsonl")) as f:
            events = [json.loads(line) for line in f]
        self.assertEqual([e["t"] for e in data["markers"]["events"]], [e["t"] for e in events])
        # Per address: what `hil pcap decode` lists, counted.
        lines = subprocess.run([HIL, "pcap", "decode", os.path.join(out, "bus.pcapng")],
                               capture_output=True, text=True, check=True).stdout.splitlines()
        by_address = {}
        for line in lines:
            words = line.split()
            by_address.setdefault(words[2], []).append(line)
        self.assertEqual({b["address"]: b["messages"] for b in data["bus"]},
                         {a: len(v) for a, v in by_address.items()})
        imu = next(b for b in data["bus"] if b["address"] == "0x68")
        self.assertEqual(imu["device"], "MPU-9150")
        self.assertEqual(imu["failures"], sum(1 for line in by_address["0x68"] if "[" in line))
        self.assertEqual(imu["failures"], 6)  # the NACK burst's six applications
        self.assertAlmostEqual(imu["per_s"], imu["messages"] / 10.0)

    def test_bad_input(self):
        p = run(["report", os.path.join(self.tmp, "no-such-run")])
        self.assertEqual(p.returncode, 2)
        self.assertIn("is not a directory", p.stderr)
        empty = os.path.join(self.tmp, "empty")
        os.makedirs(empty, exist_ok=True)
        p = run(["report", empty])
        self.assertEqual(p.returncode, 2)
        self.assertIn("no summary.json", p.stderr)
        self.assertFalse(os.path.exists(os.path.join(empty, "report.html")))
        out = os.path.join(self.tmp, "plain")
        self.assertEqual(run(["run", scenario("balance_robot.toml"), "--out", out]).returncode, 0)
        p = run(["report", out, "--plot", "x.tilt_rad,x.no_such"])
        self.assertEqual(p.returncode, 2)
        self.assertIn('no column "x.no_such"', p.stderr)
        self.assertFalse(os.path.exists(os.path.join(out, "report.html")))
        self.assertEqual([n for n in os.listdir(out) if "tmp" in n], [])
        p = run(["run", scenario("balance_robot.toml"), "--plot", "x.tilt_rad"])
        self.assertEqual(p.returncode, 2)
        self.assertIn("--plot goes with --report", p.stderr)
        # A damaged summary names the file.
        bad = os.path.join(self.tmp, "bad-summary")
        shutil.copytree(out, bad)
        with open(os.path.join(bad, "summary.json"), "w") as f:
            f.write("{\"verdict\": ")
        p = run(["report", bad])
        self.assertEqual(p.returncode, 2)
        self.assertIn("summary.json: not JSON", p.stderr)

    def test_cut_files_are_shown_up_to_the_cut_and_said(self):
        out = os.path.join(self.tmp, "cut")
        self.assertEqual(run(["run", scenario("balance_robot.toml"), "--out", out]).returncode, 0)
        trace = os.path.join(out, "trace.csv")
        size = os.path.getsize(trace)
        with open(trace, "r+b") as f:
            f.truncate(size // 2)
        os.remove(os.path.join(out, "run.mcap"))
        p = run(["report", out])
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("trace.csv ends inside line", p.stderr)
        self.assertIn("run.mcap is not there", p.stderr)
        data = embedded(os.path.join(out, "report.html"))
        self.assertTrue(any("trace.csv ends inside line" in n for n in data["notes"]))
        self.assertEqual(len(data["trace"]["values"][0]), trace_rows(out) - 1)
        self.assertIsNone(data["loop"])

    def test_a_report_that_cannot_be_written_is_an_error(self):
        out = os.path.join(self.tmp, "blocked")
        self.assertEqual(run(["run", scenario("balance_robot.toml"), "--out", out]).returncode, 0)
        os.makedirs(os.path.join(out, "report.html", "in-the-way"))
        p = run(["run", scenario("balance_robot.toml"), "--out", out, "--force", "--report"])
        self.assertEqual(p.returncode, 3, p.stdout + p.stderr)  # PASS, but no report: ERROR
        self.assertIn("result: PASS", p.stdout)
        self.assertIn("result: ERROR (the run's report could not be written", p.stdout)
        self.assertIn("hil report: cannot write", p.stderr)
        self.assertEqual([n for n in os.listdir(out) if "tmp" in n], [])


if __name__ == "__main__":
    unittest.main()
