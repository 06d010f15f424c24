# SPDX-License-Identifier: MIT
"""The shipped experiments (examples/experiments/*/): each plan lists the number of runs its
README states, and the runs that decide each README's headline give the verdict the README
reports. Each run is taken from `hil campaign list PLAN --json` (its scenario, its exact
`--set`s and its command) and run alone with `hil run`. Virtual time with cpu_time = "fixed"
makes it the campaign's run, byte for byte."""
import json
import os
import re
import subprocess
import tempfile
import unittest

from hil_harness import HIL, SRC

EXPERIMENTS = os.path.join(SRC, "examples", "experiments")
NAMES = ("robot_regulation", "robot_delay", "pendulum_rates", "maglev_noise")


def hil(*args, timeout=120):
    env = dict(os.environ)
    for k in ("SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX", "PARALLEL_SEQ"):
        env.pop(k, None)
    return subprocess.run([HIL, *args], capture_output=True, text=True, timeout=timeout, env=env)


def plan_path(name):
    return os.path.join(EXPERIMENTS, name, "campaign.toml")


def readme(name):
    with open(os.path.join(EXPERIMENTS, name, "README.md")) as f:
        return f.read()


_LISTED = {}


def listed(name):
    """The plan's runs, as `hil campaign list --json` prints them (cached per plan)."""
    if name not in _LISTED:
        r = hil("campaign", "list", plan_path(name), "--json")
        assert r.returncode == 0, r.stdout + r.stderr
        _LISTED[name] = [json.loads(line) for line in r.stdout.splitlines() if line.strip()]
    return _LISTED[name]


def pick(name, want):
    """The one listed run whose params include `want` (a dict of dotted keys)."""
    hits = [e for e in listed(name) if all(e["params"].get(k) == v for k, v in want.items())]
    assert len(hits) == 1, "%s: %d runs match %r" % (name, len(hits), want)
    return hits[0]


class Runner:
    def __init__(self, test):
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-experiments-")
        test.addCleanup(self.tmp.cleanup)
        self.n = 0

    def run(self, entry, command=None, drop=()):
        """Runs one listed run alone; returns (its directory, summary.json)."""
        self.n += 1
        out = os.path.join(self.tmp.name, "r%03d" % self.n)
        args = ["--log-level", "warn", "run", entry["scenario"]]
        for s in entry["sets"]:
            if not s.startswith(tuple(drop)):
                args += ["--set", s]
        # --out between the last --set and "--": with --set right before it, a command with
        # flags ("-- balance_pid --controller pid") is refused as unexpected arguments.
        args += ["--out", out]
        command = command if command is not None else entry.get("command")
        if command:
            args += ["--", *command]
        r = hil(*args)
        self.last = r
        with open(os.path.join(out, "summary.json")) as f:
            return out, json.load(f)


def result(summary):
    return summary["verdict"]["result"]


class PlansTest(unittest.TestCase):
    def test_each_plan_lists_the_run_count_its_readme_states(self):
        for name in NAMES:
            with self.subTest(experiment=name):
                m = re.search(r"Measured 2026-12-24 with hil-bridge [^,]+\(on [0-9a-f]+\), (\d+) runs, [\d.]+ s on 2 cores\.",
                              readme(name))
                self.assertTrue(m, "%s/README.md has no 'Measured ...' line" % name)
                r = hil("campaign", "list", plan_path(name))
                self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
                first = r.stdout.splitlines()[0]
                self.assertRegex(first, r"^%s: %s run\(s\) = " % (name, m.group(1)))
                self.assertEqual(len(listed(name)), int(m.group(1)))


class RobotRegulationTest(unittest.TestCase):
    """examples/experiments/robot_regulation/README.md."""
    KP = "device.md25.options.regulation_kp"
    KI = "device.md25.options.regulation_ki"

    def entry(self, controller, kp, ki, tilt, sample=0):
        return pick("robot_regulation", {"case.command": "balance_pid --controller " + controller,
                                           "device.md25.options.regulation_kp": kp,
                                           "device.md25.options.regulation_ki": ki,
                                           "plant.params.initial_tilt_deg": tilt, "mc.sample": sample})

    def test_published_pid_falls_from_half_a_degree_at_the_default_regulation(self):
        runner = Runner(self)
        _, s = runner.run(self.entry("pid", 0.5, 6.0, 0.5))
        self.assertEqual(result(s), "FAIL", runner.last.stdout)
        self.assertIn("time_to_fall_s", s["metrics"])

    def test_both_published_controllers_hold_from_1_deg_at_kp_4_ki_48_and_the_pid_not_from_3(self):
        runner = Runner(self)
        for controller in ("pid", "fopid"):
            _, s = runner.run(self.entry(controller, 4.0, 48.0, 1.0))
            self.assertEqual(result(s), "PASS", (controller, runner.last.stdout))
        _, s = runner.run(self.entry("pid", 4.0, 48.0, 3.0))
        self.assertEqual(result(s), "FAIL", runner.last.stdout)
        self.assertIn("time_to_fall_s", s["metrics"])  # it falls, not merely swings

    def test_published_pid_never_holds_from_3_deg_at_any_regulation(self):
        runner = Runner(self)
        runs = [e for e in listed("robot_regulation") if e["params"]["case.command"] == "balance_pid --controller pid"
                and e["params"]["plant.params.initial_tilt_deg"] == 3.0]
        self.assertEqual(len(runs), 120)  # 24 settings x 5 seeds
        for e in runs:
            _, s = runner.run(e)
            self.assertEqual(result(s), "FAIL", runner.last.stdout)
            self.assertIn("time_to_fall_s", s["metrics"], e["sets"])  # none even stays up

    def test_retuned_pid_holds_from_5_deg_but_not_8_at_the_default_regulation(self):
        runner = Runner(self)
        _, s = runner.run(self.entry("pid-retuned", 0.5, 6.0, 5.0))
        self.assertEqual(result(s), "PASS", runner.last.stdout)
        _, s = runner.run(self.entry("pid-retuned", 0.5, 6.0, 8.0))
        self.assertEqual(result(s), "FAIL", runner.last.stdout)

    def test_regulation_gains_zero_is_the_trace_of_no_regulation(self):
        runner = Runner(self)
        e = self.entry("pid-retuned", 0.0, 0.0, 1.0)
        a, _ = runner.run(e)
        b, _ = runner.run(e, command=e["command"] + ["--no-regulation"], drop=(self.KP + "=", self.KI + "="))
        with open(os.path.join(a, "trace.csv"), "rb") as fa, open(os.path.join(b, "trace.csv"), "rb") as fb:
            self.assertEqual(fa.read(), fb.read())


class RobotDelayTest(unittest.TestCase):
    """examples/experiments/robot_delay/README.md: where each controller stops holding."""

    def entry(self, controller, kp, ki, tilt, delay_ms, sample=0):
        return pick("robot_delay", {"case.command": "balance_pid --controller " + controller,
                                      "device.md25.options.regulation_kp": kp,
                                      "device.md25.options.regulation_ki": ki,
                                      "plant.params.initial_tilt_deg": tilt,
                                      "fault[left-motor-delay].delay_ms": delay_ms,
                                      "fault[right-motor-delay].delay_ms": delay_ms, "mc.sample": sample})

    def check(self, cases, samples=(0,)):
        runner = Runner(self)
        for (controller, kp, ki, tilt, delay_ms), want in cases:
            for sample in samples:
                with self.subTest(controller=controller, tilt=tilt, delay_ms=delay_ms, sample=sample):
                    self.check_one(runner, self.entry(controller, kp, ki, tilt, delay_ms, sample), want)

    def check_one(self, runner, entry, want):
        _, s = runner.run(entry)
        self.assertEqual(result(s), want, runner.last.stdout)
        self.assertEqual({d["name"] for d in s["faults"]["declared"] if d["applied"]},
                         {"left-motor-delay", "right-motor-delay"})

    def test_published_pid_holds_4_ms_and_not_10_ms(self):
        self.check([(("pid", 2.0, 48.0, 0.5, 4.0), "PASS"), (("pid", 2.0, 48.0, 0.5, 10.0), "FAIL")])

    def test_published_fopid_holds_10_ms_and_not_20_ms(self):
        self.check([(("fopid", 2.0, 48.0, 0.5, 10.0), "PASS"), (("fopid", 2.0, 48.0, 0.5, 20.0), "FAIL")])

    def test_retuned_pid_holds_35_ms_and_not_45_ms(self):
        self.check([(("pid-retuned", 0.5, 6.0, 1.0, 35.0), "PASS"), (("pid-retuned", 0.5, 6.0, 1.0, 45.0), "FAIL")])

    def test_retuned_pid_holds_every_seed_and_tilt_at_35_ms_at_the_default_regulation(self):
        self.check([(("pid-retuned", 0.5, 6.0, tilt, 35.0), "PASS") for tilt in (0.5, 1.0, 3.0)]
                   + [(("pid-retuned", 0.5, 6.0, 3.0, 40.0), "FAIL")], samples=range(5))


class PendulumRatesTest(unittest.TestCase):
    """examples/experiments/pendulum_rates/README.md: all sets hold at 200 Hz, none at 500 or 1000."""
    GAINS = {1: "1,0.79,-45.92,1.35,94.14,15.87", 3: "3.16,2.93,-55.13,2.36,125.76,20.71"}

    def entry(self, gain_set, rate, theta1, theta2):
        command = "double_pendulum_lqr --gains %s --rate %d --duration 20" % (self.GAINS[gain_set], rate)
        return pick("pendulum_rates", {"case.command": command, "plant.params.initial_theta1_rad": theta1,
                                         "plant.params.initial_theta2_rad": theta2})

    def test_gain_set_1_holds_from_0_1_rad_at_200_hz(self):
        runner = Runner(self)
        _, s = runner.run(self.entry(1, 200, 0.1, 0.0))
        self.assertEqual(result(s), "PASS", runner.last.stdout)

    def test_no_gain_set_holds_from_any_angle_at_500_hz(self):
        runner = Runner(self)
        runs = [e for e in listed("pendulum_rates") if "--rate 500 " in e["params"]["case.command"]]
        self.assertEqual(len(runs), 72)
        for e in runs:
            _, s = runner.run(e)
            self.assertEqual(result(s), "FAIL", (e["params"], runner.last.stdout))

    def test_faster_loops_lose_the_cart_from_0_02_rad(self):
        runner = Runner(self)
        for gain_set, rate in ((1, 500), (3, 1000)):
            with self.subTest(gain_set=gain_set, rate=rate):
                _, s = runner.run(self.entry(gain_set, rate, 0.02, 0.0))
                self.assertEqual(result(s), "FAIL", runner.last.stdout)
                self.assertEqual(s["controller"]["exit_code"], 4)  # "cart beyond 0.23 m: stopped"


class MaglevNoiseTest(unittest.TestCase):
    """examples/experiments/maglev_noise/README.md."""
    NOISE = "device.sensor.options.noise_v_rms"

    def entries(self, step, noise):
        return [e for e in listed("maglev_noise")
                if e["params"]["case.command"] == "maglev_posicast --steps 0.1:%s" % step
                and e["params"][self.NOISE] == noise]

    def test_no_ball_lost_in_20_seeds_at_0_05_v_without_a_step(self):
        runner = Runner(self)
        runs = self.entries("0", 0.05)
        self.assertEqual(len(runs), 20)
        lost = 0
        for e in runs:
            _, s = runner.run(e)
            self.assertIn(result(s), ("PASS", "FAIL"), runner.last.stdout)
            lost += result(s) == "FAIL"
        self.assertEqual(lost, 0)

    def test_the_ball_is_lost_at_0_1_v_without_a_step(self):
        runner = Runner(self)
        for e in self.entries("0", 0.1)[:3]:
            _, s = runner.run(e)
            self.assertEqual(result(s), "FAIL", runner.last.stdout)
            self.assertGreaterEqual(s["events"].get("lost", 0), 1)  # the run goes on: it may count more

    def test_a_minus_4_v_step_loses_the_ball_without_noise(self):
        runner = Runner(self)
        out, s = runner.run(self.entries("-4", 0.0)[0])
        self.assertEqual(result(s), "FAIL", runner.last.stdout)
        with open(os.path.join(out, "events.jsonl")) as f:
            lost = [e for e in map(json.loads, f) if e["kind"] == "lost"]
        self.assertTrue(lost)
        self.assertIn("fell onto the stand", lost[0]["detail"])
        self.assertAlmostEqual(lost[0]["t"], 0.226, delta=0.001)


if __name__ == "__main__":
    unittest.main()
