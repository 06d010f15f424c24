# SPDX-License-Identifier: MIT
"""report.html (`hil report`, `hil run --report`) opened in Debian's headless Chromium through
playwright-core (npm, installed in the build tree): no console or page error, no request at all
(the page is one file), the plots each rig's report is expected to draw, each with every trace
row as a data point, a screenshot that is not blank; the verdict on the page is summary.json's,
also for a failing run; markers, step windows, loop periods and bus statistics are the run's own
numbers; bad input is refused with the reason and leaves nothing behind."""
import fcntl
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
        self.assertIn("run.mcap is gone (summary.json says the run wrote it)", p.stderr)
        data = embedded(os.path.join(out, "report.html"))
        self.assertTrue(any("trace.csv ends inside line" in n for n in data["notes"]))
        self.assertEqual(len(data["trace"]["values"][0]), trace_rows(out) - 1)
        self.assertIsNone(data["loop"])
        # Cut at a row's end, the file reads as whole: summary.json's count says otherwise.
        with open(trace) as f:
            lines = f.readlines()
        with open(trace, "w") as f:
            f.writelines(lines[:501])
        p = run(["report", out])
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("trace.csv has 500 rows where summary.json recorded 1001", p.stderr)

    def test_a_report_that_cannot_be_written_is_an_error(self):
        out = os.path.join(self.tmp, "blocked")
        self.assertEqual(run(["run", scenario("balance_robot.toml"), "--out", out]).returncode, 0)
        os.makedirs(os.path.join(out, "report.html", "in-the-way"))
        p = run(["run", scenario("balance_robot.toml"), "--out", out, "--force", "--report"])
        self.assertEqual(p.returncode, 3, p.stdout + p.stderr)  # it held, but no report: ERROR
        self.assertNotIn("result: PASS", p.stdout)
        self.assertIn("result: ERROR", p.stdout)
        self.assertIn("hil report: cannot write", p.stderr)
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        self.assertEqual(summary["verdict"]["result"], "ERROR")  # on disk too
        self.assertFalse(summary["passed"])
        self.assertTrue(any("report.html was not written" in c.get("why", "")
                            for c in summary["verdict"]["causes"]), summary["verdict"])
        self.assertEqual([n for n in os.listdir(out) if "tmp" in n], [])

    def test_a_plot_typo_is_invalid_before_the_run(self):
        out = os.path.join(self.tmp, "typo")
        for bad, message in (("x.tilt_rad,x.no_such", 'no column "x.no_such"'),
                             ("x.tilt_rad,", "an empty column name")):
            p = run(["run", scenario("balance_robot.toml"), "--out", out, "--report", "--plot", bad])
            self.assertEqual(p.returncode, 2, p.stdout + p.stderr)
            self.assertIn(message, p.stderr)
            self.assertFalse(os.path.exists(out), "the run started")

    def test_no_report_while_a_run_holds_the_directory(self):
        out = os.path.join(self.tmp, "held")
        self.assertEqual(run(["run", scenario("balance_robot.toml"), "--out", out]).returncode, 0)
        fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # what hil run holds while it writes
            p = run(["report", out])
            self.assertEqual(p.returncode, 2)
            self.assertIn("is in use by a hil run", p.stderr)
            self.assertFalse(os.path.exists(os.path.join(out, "report.html")))
        finally:
            os.close(fd)
        # --out is an HTML file, never one of the run's own.
        p = run(["report", out, "--out", os.path.join(out, "summary.json")])
        self.assertEqual(p.returncode, 2)
        self.assertIn("ending in .html", p.stderr)
        with open(os.path.join(out, "summary.json")) as f:
            json.load(f)

    @unittest.skipUnless(HAVE_BROWSER or os.environ.get("HIL_NO_SKIP") == "1",
                         "chromium, node or playwright-core missing")
    def test_a_fault_after_an_event_is_drawn_where_it_acted(self):
        with open(scenario("balance_robot_faults.toml")) as f:
            text = f.read().replace('extends = "balance_robot.toml"',
                                    f'extends = "{scenario("balance_robot.toml")}"')
        text += ("\n[[fault]]\nname = \"after-nack\"\ntarget = \"imu.gyro_y_radps\"\nkind = \"noise\"\n"
                 "stddev = 0.01\nafter_event = \"i2c_nack\"\nfrom_s = 1.0\nfor_s = 1.0\n"
                 "\n[[fault]]\nname = \"never\"\ntarget = \"imu.gyro_y_radps\"\nkind = \"noise\"\n"
                 "stddev = 0.01\nafter_event = \"fell\"\nfrom_s = 0.0\nfor_s = 1.0\noptional = true\n")
        path = os.path.join(self.tmp, "after_event.toml")
        with open(path, "w") as f:
            f.write(text)
        out = os.path.join(self.tmp, "after_event")
        p = run(["run", path, "--out", out, "--report"])
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        with open(os.path.join(out, "summary.json")) as f:
            declared = {d["name"]: d for d in json.load(f)["faults"]["declared"]}
        seen = browse(os.path.join(out, "report.html"), os.path.join(self.tmp, "ae.png"))
        self.assertEqual(seen["page_errors"], [])
        windows = {w["name"]: w for w in seen["report"]["fault_windows"]}
        opened = declared["after-nack"]["opened_s"]
        self.assertAlmostEqual(windows["after-nack"]["from"], opened + 1.0)
        self.assertAlmostEqual(windows["after-nack"]["to"], opened + 2.0)
        self.assertLessEqual(windows["after-nack"]["from"], declared["after-nack"]["first_s"])
        self.assertTrue(windows["never"]["never_opened"])
        self.assertIsNone(windows["never"]["from"])
        self.assertAlmostEqual(windows["imu-nack-burst"]["from"], 3.0)


PLAN = """[campaign]
name = "report_html"
scenario = "{scenario}"
seed = 5
[[matrix]]
command = [["balance_pid", "--controller", "pid"], ["balance_pid", "--controller", "pid-retuned"]]
[[sweep]]
key = "device.md25.options.regulation_kp"
values = [0.0, 0.5]
[[sweep]]
key = "plant.params.initial_tilt_deg"
values = [1.0, 3.0, 8.0]
[monte_carlo]
n = 2
"""


class CampaignReportTest(unittest.TestCase):
    """`hil campaign report DIR --html`: the campaign's page and the worst runs' own reports."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="hil-campaign-report-")
        cls.plan = os.path.join(cls.tmp, "plan.toml")
        with open(cls.plan, "w") as f:
            f.write(PLAN.format(scenario=scenario("balance_robot.toml")))
        cls.dir = os.path.join(cls.tmp, "campaign")
        p = run(["campaign", "run", cls.plan, "--out", cls.dir, "--jobs", "2"], timeout=300)
        assert p.returncode == 0, p.stdout + p.stderr

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    @unittest.skipUnless(HAVE_BROWSER or os.environ.get("HIL_NO_SKIP") == "1",
                         "chromium, node or playwright-core missing")
    def test_the_page_and_the_worst_runs(self):
        p = run(["campaign", "report", self.dir, "--html"])
        html = os.path.join(self.dir, "report.html")
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertIn(f"report: {html}", p.stdout)
        with open(os.path.join(self.dir, "report.json")) as f:
            report = json.load(f)
        data = embedded(html)
        self.assertEqual(data["report"]["pass_rate"], report["pass_rate"])
        # Seeds beyond 2^53 reach the page as text, digit for digit.
        for r, shown in zip(report["runs"], data["report"]["runs"]):
            seed = r["params"]["run.seed"]
            self.assertEqual(str(seed), str(shown["params"]["run.seed"]))
            if seed > 2 ** 53:
                self.assertIsInstance(shown["params"]["run.seed"], str)
        worst = {m["worst"]["index"] for m in report["metrics"].values()}
        for r in report["runs"]:
            link = data["links"][r["index"]]
            if r["index"] in worst:
                self.assertEqual(link, f"runs/{r['index']:05d}/report.html")
                self.assertTrue(os.path.isfile(os.path.join(self.dir, link)))
            else:
                self.assertEqual(link, f"runs/{r['index']:05d}/")
        seen = browse(html, os.path.join(self.tmp, "campaign.png"))
        self.assertEqual(seen["console_errors"], [])
        self.assertEqual(seen["page_errors"], [])
        self.assertEqual(seen["requests"], [])
        self.assertEqual(seen["report"]["errors"], [])
        self.assertGreater(seen["variance"]["variance"], 100.0)
        self.assertTrue(seen["verdict"].startswith("complete"), seen["verdict"])
        # One heat map per case over the two swept axes; each cell is the groups' counts.
        heat = seen["report"]["heatmaps"]
        self.assertEqual(len(heat), 2)
        for h in heat:
            for gi, g in enumerate(report["groups"]):
                case, rest = divmod(gi, 6)
                kp, tilt = divmod(rest, 3)
                if case == h["case"]:
                    self.assertEqual(h["cells"][kp][tilt], [g["pass"], g["pass"] + g["fail"]])
        kinds = [p["kind"] for p in seen["report"]["plots"]]
        metrics = report["metric_names"]
        self.assertEqual(kinds.count("ecdf"), len(metrics))
        self.assertEqual(kinds.count("scatter"),
                         sum(1 for m in metrics for _ in ("kp", "tilt")
                             if any(isinstance(r["metrics"].get(m), (int, float)) for r in report["runs"])))
        for p in seen["report"]["plots"]:
            self.assertGreater(p["points"], 0, p["title"])
        # A worst run's own report opens too.
        index = sorted(worst)[0]
        run_seen = browse(os.path.join(self.dir, data["links"][index]), os.path.join(self.tmp, "worst.png"))
        self.assertEqual(run_seen["page_errors"], [])
        with open(os.path.join(self.dir, "runs", f"{index:05d}", "summary.json")) as f:
            self.assertTrue(run_seen["verdict"].startswith(json.load(f)["verdict"]["result"]))

    @unittest.skipUnless(HAVE_BROWSER or os.environ.get("HIL_NO_SKIP") == "1",
                         "chromium, node or playwright-core missing")
    def test_an_incomplete_campaign_says_so(self):
        copy = os.path.join(self.tmp, "incomplete")
        shutil.copytree(self.dir, copy)
        self.assertEqual(run(["report", os.path.join(copy, "runs", "00003")]).returncode, 0)
        os.remove(os.path.join(copy, "runs", "00003", "summary.json"))
        p = run(["campaign", "report", copy, "--html"])
        self.assertEqual(p.returncode, 1, p.stdout + p.stderr)  # incomplete
        seen = browse(os.path.join(copy, "report.html"), os.path.join(self.tmp, "incomplete.png"))
        self.assertTrue(seen["verdict"].startswith("INCOMPLETE: 1 of 24 runs"), seen["verdict"])
        self.assertEqual(seen["page_errors"], [])
        # The run without a verdict links to its directory, not to the report it had before.
        self.assertEqual(embedded(os.path.join(copy, "report.html"))["links"][3], "runs/00003/")


if __name__ == "__main__":
    unittest.main()
