# SPDX-License-Identifier: MIT
"""Docs true: every measured figure the READMEs state about a deterministic (virtual-time) run
is re-measured here, and every file the docs cite exists in the repository."""
import csv
import json
import os
import re
import subprocess
import tempfile
import unittest

from hil_harness import HIL, SRC

SCENARIOS = os.path.join(SRC, "scenarios")


def read(path):
    with open(os.path.join(SRC, path)) as f:
        return f.read()


def hil_run(scenario, out, *extra):
    r = subprocess.run([HIL, "--log-level", "warn", "run", os.path.join(SCENARIOS, scenario), "--out", out, *extra],
                       capture_output=True, text=True, timeout=300)
    with open(os.path.join(out, "summary.json")) as f:
        return r, json.load(f)


def figures_block(text):
    m = re.search(r"<!-- figures: checked by tests/integration/test_docs.py -->(.*?)<!-- end figures -->", text, re.S)
    assert m, "the marked figures block is missing"
    return m.group(1)


class BalancePidReadmeTest(unittest.TestCase):
    """examples/controllers/balance_pid/README.md: the controllers table."""

    FLAGS = {"`pid` — thesis table 5.2": ["--controller", "pid"],
             "`pid-zoh`": ["--controller", "pid-zoh"],
             "`fopid` — thesis table 5.1": ["--controller", "fopid"],
             "`pid` with `--no-regulation`": ["--controller", "pid", "--no-regulation"],
             "`fopid` with `--no-regulation`": ["--controller", "fopid", "--no-regulation"],
             "**`pid-retuned`** (default)": []}

    def test_every_row_of_the_controllers_table_is_what_the_run_measures(self):
        rows = [line for line in figures_block(read("examples/controllers/balance_pid/README.md")).splitlines()
                if line.startswith("| ") and "---" not in line and "controller |" not in line]
        self.assertEqual(len(rows), len(self.FLAGS), rows)
        with tempfile.TemporaryDirectory(prefix="hil-docs-") as tmp:
            for row in rows:
                label, result = [c.strip() for c in row.strip("|").split(" | ")]
                flags = next(v for k, v in self.FLAGS.items() if label.startswith(k))
                with self.subTest(controller=label):
                    out = os.path.join(tmp, str(abs(hash(label))))
                    r, s = hil_run("balance_robot.toml", out, "--", "balance_pid", *flags)
                    m = s["metrics"]
                    fell = re.search(r"falls at t = (\d+\.\d+) s", result)
                    if fell:
                        self.assertEqual(f"{m['time_to_fall_s']:.2f}", fell.group(1), r.stdout)
                        continue
                    held = re.search(r"max \\\|tilt\\\| after 2 s (\d+\.\d+)°, RMS (\d+\.\d+)°", result)
                    self.assertIsNotNone(held, result)
                    self.assertIsNone(m["time_to_fall_s"])
                    self.assertEqual(f"{m['max_abs_tilt_after_settle_deg']:.2f}", held.group(1))
                    self.assertEqual(f"{m['rms_tilt_after_settle_deg']:.2f}", held.group(2))

    def test_the_30_s_figure(self):
        m = re.search(r"Over 30 s the default holds too \(RMS (\d+\.\d+)° after 2 s\)",
                      read("examples/controllers/balance_pid/README.md"))
        self.assertIsNotNone(m)
        with tempfile.TemporaryDirectory(prefix="hil-docs-") as tmp:
            long = os.path.join(tmp, "balance_robot_30s.toml")
            with open(long, "w") as f:
                f.write(f'extends = "{os.path.join(SCENARIOS, "balance_robot.toml")}"\n[run]\nduration_s = 30.0\n')
            r, s = hil_run(long, os.path.join(tmp, "30s"))
            self.assertEqual(s["verdict"]["result"], "PASS", r.stdout + r.stderr)
            self.assertEqual(f"{s['metrics']['rms_tilt_after_settle_deg']:.2f}", m.group(1))


class ReadmeFiguresTest(unittest.TestCase):
    """README.md: the figures it states for the DAQ rigs (virtual time: exact)."""

    def setUp(self):
        self.readme = read("README.md").replace("\n", " ")
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-docs-")

    def tearDown(self):
        self.tmp.cleanup()

    def test_the_double_pendulum_figures(self):
        m = re.search(r"\(measured: \|x\| ≤ (\d+\.\d) cm, \|θ1\| ≤ (\d+\.\d+) rad\)", self.readme)
        self.assertIsNotNone(m)
        _, s = hil_run("double_pendulum.toml", os.path.join(self.tmp.name, "dp"))
        self.assertEqual(s["verdict"]["result"], "PASS")
        extreme = {a["name"]: a.get("extreme") for a in s["assertions"]}
        self.assertEqual(f"{extreme['|x| <= 0.25 m throughout'] * 100:.1f}", m.group(1))
        decimals = len(m.group(2).split(".")[1])
        self.assertEqual(f"{extreme['|theta1| <= 0.02 rad over the last 5 s']:.{decimals}f}", m.group(2))

    def test_the_maglev_figures(self):
        m = re.search(r"\(measured: ([\d.]+) %, ([\d.]+) %, ([\d.]+) % overshoot; ([\d.]+), ([\d.]+), ([\d.]+) s\)",
                      self.readme)
        self.assertIsNotNone(m)
        _, s = hil_run("maglev.toml", os.path.join(self.tmp.name, "mg"))
        steps = [a for a in s["assertions"] if "overshoot_pct" in a]
        self.assertEqual([f"{a['overshoot_pct']:.2f}" for a in steps], list(m.groups()[:3]))
        self.assertEqual([f"{a['settling_s']:.3f}" for a in steps], list(m.groups()[3:]))
        # The controller's own README states the same run's table.
        rows = re.findall(r"^\| .+ \| ([\d.]+) % \| ([\d.]+) s \|$",
                          figures_block(read("examples/controllers/maglev_posicast/README.md")), re.M)
        self.assertEqual(rows, [(f"{a['overshoot_pct']:.2f}", f"{a['settling_s']:.3f}") for a in steps])
        lost = re.search(r"the emulator loses the ball (\d+\.\d+) s after the first step", self.readme)
        self.assertIsNotNone(lost)
        _, s = hil_run("maglev_thesis.toml", os.path.join(self.tmp.name, "mt"))
        with open(os.path.join(self.tmp.name, "mt", "events.jsonl")) as f:
            t = next(json.loads(line)["t"] for line in f if '"lost"' in line)
        self.assertEqual(f"{t - 0.1:.2f}", lost.group(1))  # the first step is at 0.1 s


class EventKindsDocTest(unittest.TestCase):
    """docs/scenarios.md's table of event kinds is what the code declares."""

    def test_the_table_matches_hil_signals_for_every_plant_and_device_type(self):
        text = read("docs/scenarios.md")
        block = re.search(r"<!-- event kinds: checked by tests/integration/test_docs.py -->(.*?)<!-- end event kinds -->",
                          text, re.S).group(1)
        table = {}
        for line in block.splitlines():
            m = (re.match(r"\| (plant|device) `(\w+)` \| (.*) \|", line) or
                 re.match(r"\| (an I2C bus|the bridge|the engine)() \| (.*) \|", line))
            if m:
                table[(m.group(1), m.group(2))] = re.findall(r"`(\w+)`", m.group(3))
        seen = {}
        for scenario in sorted(os.listdir(SCENARIOS)):  # every shipped scenario: a new type needs no edit here
            if not scenario.endswith(".toml"):
                continue
            r = subprocess.run([HIL, "signals", os.path.join(SCENARIOS, scenario), "--json"], capture_output=True,
                               text=True, timeout=60)
            self.assertEqual(r.returncode, 0, f"{scenario}: {r.stderr}")
            for e in json.loads(r.stdout)["events"]:
                what = e["what"]
                if what.startswith("plant "):
                    seen[("plant", what.split()[1])] = e["kinds"]
                elif what.startswith("device "):
                    seen[("device", re.search(r"\((\w+)\)", what).group(1))] = e["kinds"]
                elif e["source"] == "bridge":
                    seen[("the bridge", "")] = e["kinds"]
                elif e["source"] == "engine":
                    seen[("the engine", "")] = e["kinds"]
                else:
                    seen[("an I2C bus", "")] = e["kinds"]
        for key, kinds in seen.items():
            self.assertEqual(table.get(key), kinds, key)
        # Every type the loader knows is in the table (the types from its own error message).
        r = subprocess.run([HIL, "check", "/dev/null"], capture_output=True, text=True)
        with tempfile.TemporaryDirectory() as d:
            bad = os.path.join(d, "t.toml")
            with open(bad, "w") as f:
                f.write('[plant]\ntype = "x"\n')
            plants = re.search(r"plant types: ([\w, ]+)\)", subprocess.run([HIL, "check", bad], capture_output=True,
                                                                             text=True).stderr).group(1).split(", ")
            with open(bad, "w") as f:
                f.write('[plant]\ntype = "bench"\n[[device]]\nname = "d"\ntype = "x"\n')
            devices = re.search(r"device types: ([\w, ]+)\)", subprocess.run([HIL, "check", bad], capture_output=True,
                                                                              text=True).stderr).group(1).split(", ")
        self.assertEqual(sorted(k[1] for k in table if k[0] == "plant"), sorted(plants))
        self.assertEqual(sorted(k[1] for k in table if k[0] == "device"), sorted(devices))
        # Every type's row was checked against what the code declares (a shipped scenario uses it).
        self.assertEqual(sorted(k[1] for k in seen if k[0] == "device"), sorted(devices))
        self.assertEqual(sorted(k[1] for k in seen if k[0] == "plant"), sorted(plants))
        self.assertNotEqual(r.returncode, 0)


class TypesDocTest(unittest.TestCase):
    """docs/types.md is what `hil types --markdown` prints from the type records."""

    def test_the_file_is_what_the_records_say(self):
        r = subprocess.run([HIL, "types", "--markdown"], capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(read("docs/types.md"), r.stdout,
                         "docs/types.md is stale: regenerate it with `hil types --markdown > docs/types.md`")

    def test_every_type_the_loader_knows_is_described(self):
        types = json.loads(subprocess.run([HIL, "types", "--json"], capture_output=True, text=True,
                                          timeout=60).stdout)
        with tempfile.TemporaryDirectory() as d:
            bad = os.path.join(d, "t.toml")
            with open(bad, "w") as f:
                f.write('[plant]\ntype = "bench"\n[[device]]\nname = "d"\ntype = "x"\n')
            devices = re.search(r"device types: ([\w, ]+)\)", subprocess.run(
                [HIL, "check", bad], capture_output=True, text=True).stderr).group(1).split(", ")
        self.assertEqual([t["type"] for t in types["devices"]], devices)
        for t in types["devices"] + types["plants"]:
            rows = t.get("options", t.get("params"))
            self.assertTrue(rows, t["type"])
            self.assertEqual(len({row["key"] for row in rows}), len(rows), t["type"])

    def test_an_unknown_type_is_an_error_with_a_suggestion(self):
        r = subprocess.run([HIL, "types", "mpu9251"], capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 2)
        self.assertIn('did you mean "mpu9250"', r.stderr)
        self.assertEqual(r.stdout, "")


def source_files():
    """Every source and documentation file of the repository (not build trees or runs)."""
    for root, dirs, files in os.walk(SRC):
        dirs[:] = [d for d in dirs if not d.startswith(("build", ".git", "runs", "node_modules"))]
        for name in files:
            if name.endswith((".cpp", ".hpp", ".c", ".h", ".py", ".md", ".toml", ".txt", ".sh")):
                yield os.path.join(root, name)


class CitationsTest(unittest.TestCase):
    """Every document the code and docs cite is in the repository."""

    def test_cited_reference_documents_exist(self):
        cited = set()
        for path in source_files():
            with open(path, errors="replace") as f:
                for m in re.finditer(r"docs/[\w./-]+\.md", f.read()):
                    cited.add((m.group(0).rstrip("."), os.path.relpath(path, SRC)))
        self.assertGreater(len(cited), 10)
        missing = sorted(f"{doc} (cited in {where})" for doc, where in cited if not os.path.exists(os.path.join(SRC, doc)))
        self.assertEqual(missing, [])

    def test_no_citation_points_outside_the_repository(self):
        outside = []
        for path in source_files():
            if os.path.samefile(path, __file__):
                continue
            with open(path, errors="replace") as f:
                for n, line in enumerate(f, 1):
                    # Bare names of the design documents that live outside the repository.
                    if re.search(r"(?<![/\w])(seed-systems\.md|shared/reference|\.\./shared)", line, re.I):
                        outside.append(f"{os.path.relpath(path, SRC)}:{n}: {line.strip()}")
        self.assertEqual(outside, [])


if __name__ == "__main__":
    unittest.main()
