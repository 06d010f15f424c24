# SPDX-License-Identifier: MIT
"""`hil campaign export --slurm` on a real Slurm: a private single-node cluster (slurm_cluster.py,
munged + slurmctld + slurmd started and stopped here) runs the exported array job (12 runs in
chunks of 4: 3 array tasks, 2 at a time); every task completes with exit 0 and writes its log,
and `hil campaign report` of that directory equals the report of the same plan run locally with
`hil campaign run --jobs 2`, once the keys that may differ by where and how fast a run ran are
dropped (run_directory, replay, wall_time_s, at any depth).

Slurm that cannot be started fails this test with the reason (a daemon's log tail); with
HIL_NO_SLURM=1 in the environment it skips with that reason instead."""
import json
import os
import subprocess
import sys
import tempfile
import time
import unittest

from hil_harness import HIL, SRC
from slurm_cluster import SlurmCluster

SCENARIO = os.path.abspath(os.path.join(SRC, "scenarios", "balance_robot.toml"))
TILTS = [2.0, 6.0, 10.0]
DURATIONS = [3.0, 4.0, 5.0, 6.0]  # above the assertion window that starts at 2 s
CHUNK = 4
RUNS = len(TILTS) * len(DURATIONS)
TASKS = -(-RUNS // CHUNK)  # 12 runs in chunks of 4: 3 array tasks
VOLATILE_KEYS = {"run_directory", "replay", "wall_time_s"}  # where and how fast a run ran


def plan_text():
    def toml_list(values):
        return "[" + ", ".join(repr(float(v)) for v in values) + "]"
    return ("[campaign]\n"
            'name = "slurm_smoke"\n'
            f"scenario = {json.dumps(SCENARIO)}\n"
            "seed = 3\n"
            "[[sweep]]\n"
            'key = "plant.params.initial_tilt_deg"\n'
            f"values = {toml_list(TILTS)}\n"
            "[[sweep]]\n"
            'key = "run.duration_s"\n'
            f"values = {toml_list(DURATIONS)}\n")


def without_volatile(value):
    """value with every dict key in VOLATILE_KEYS removed, at any depth."""
    if isinstance(value, dict):
        return {k: without_volatile(v) for k, v in value.items() if k not in VOLATILE_KEYS}
    if isinstance(value, list):
        return [without_volatile(v) for v in value]
    return value


def hil(*args, timeout=300):
    return subprocess.run([HIL, *args], capture_output=True, text=True, timeout=timeout)


def describe(cmd, r):
    return f"`hil {' '.join(cmd)}` exited {r.returncode}\nstdout:\n{r.stdout}\nstderr:\n{r.stderr}"


class CampaignSlurmTest(unittest.TestCase):
    cluster = None
    start_error = None

    @classmethod
    def setUpClass(cls):
        cls.timings = {}
        cls.tmp = tempfile.TemporaryDirectory(prefix="hil-slurm-")
        t = time.monotonic()
        cluster = SlurmCluster(os.path.join(cls.tmp.name, "cluster"))
        try:
            cluster.__enter__()
            cls.cluster = cluster
        except Exception as e:  # reported by the test below, not as a setUpClass error
            cls.start_error = f"{type(e).__name__}: {e}"
            if os.environ.get("HIL_NO_SLURM") == "1":
                cls.tmp.cleanup()
                raise unittest.SkipTest(f"HIL_NO_SLURM=1 and Slurm could not be started: {cls.start_error}")
        cls.timings["slurm start"] = time.monotonic() - t

    @classmethod
    def tearDownClass(cls):
        t = time.monotonic()
        if cls.cluster is not None:
            cls.cluster.__exit__(None, None, None)
        cls.timings["slurm stop"] = time.monotonic() - t
        cls.tmp.cleanup()
        print("\ntimings: " + ", ".join(f"{k} {v:.2f} s" for k, v in cls.timings.items()), file=sys.stderr)

    def phase(self, name, t0):
        self.timings[name] = time.monotonic() - t0

    def report(self, directory):
        cmd = ["campaign", "report", directory, "--json"]
        r = hil(*cmd)
        self.assertEqual(r.returncode, 0, describe(cmd, r))
        try:
            report = json.loads(r.stdout)
        except json.JSONDecodeError as e:
            self.fail(f"{describe(cmd, r)}\nstdout is not JSON: {e}")
        with open(os.path.join(directory, "report.json")) as f:
            self.assertEqual(json.load(f), report, "report.json differs from what --json printed")
        for key in ("runs", "groups"):
            self.assertIn(key, report, f"`hil {' '.join(cmd)}` has no {key!r}: {sorted(report)}")
        return report

    def test_the_exported_array_job_runs_on_slurm_and_reports_as_a_local_run(self):
        if self.start_error:
            self.fail(f"Slurm could not be started (HIL_NO_SLURM=1 skips instead): {self.start_error}")
        work = self.tmp.name
        plan = os.path.join(work, "plan", "slurm_smoke.toml")
        os.makedirs(os.path.dirname(plan))
        with open(plan, "w") as f:
            f.write(plan_text())
        slurm_out = os.path.join(work, "slurm")
        local_out = os.path.join(work, "local")

        t = time.monotonic()
        cmd = ["campaign", "export", plan, "--slurm", "--out", slurm_out, "--chunk", str(CHUNK),
               "--throttle", "2"]
        r = hil(*cmd, timeout=60)
        self.phase("export", t)
        self.assertEqual(r.returncode, 0, describe(cmd, r))
        script = os.path.join(slurm_out, "campaign.sbatch")
        self.assertTrue(os.path.isfile(script), describe(cmd, r))
        printed = r.stdout.strip().splitlines()
        self.assertTrue(printed and os.path.realpath(printed[-1].strip()) == os.path.realpath(script),
                        f"export should print {script}\n{describe(cmd, r)}")

        t = time.monotonic()
        job = self.cluster.sbatch(script, cwd=slurm_out)
        tasks = self.cluster.wait_job(job, timeout=240)
        self.phase("slurm array job", t)
        logs = {tid: os.path.join(slurm_out, "logs", f"{job}_{tid}.out") for tid in range(TASKS)}

        def log_tails():
            text = ""
            for tid, path in logs.items():
                text += f"--- {path} ---\n"
                try:
                    with open(path, errors="replace") as f:
                        text += "".join(f.readlines()[-20:])
                except OSError as e:
                    text += f"({e})\n"
            return text

        self.assertEqual(sorted(tasks), list(range(TASKS)), f"array tasks of job {job}: {tasks}")
        for tid, info in tasks.items():
            self.assertEqual((info["state"], info["exit_code"]), ("COMPLETED", "0:0"),
                             f"array task {job}_{tid}: {info}\n{log_tails()}")
        log_dir = os.path.join(slurm_out, "logs")
        present = sorted(os.listdir(log_dir)) if os.path.isdir(log_dir) else "no logs/ directory"
        for tid, path in logs.items():
            self.assertTrue(os.path.isfile(path), f"no log {path}; {log_dir} has {present}")

        t = time.monotonic()
        slurm_report = self.report(slurm_out)
        self.phase("report (slurm)", t)

        t = time.monotonic()
        cmd = ["campaign", "run", plan, "--out", local_out, "--jobs", "2"]
        r = hil(*cmd, timeout=300)
        self.phase("local run --jobs 2", t)
        self.assertEqual(r.returncode, 0, describe(cmd, r))
        local_report = self.report(local_out)

        self.assertEqual(len(slurm_report["runs"]), RUNS, json.dumps(slurm_report["runs"], indent=1)[:4000])
        for key in ("runs", "groups", "counts", "pass_rate", "metrics", "first_failing"):
            self.assertEqual(without_volatile(slurm_report[key]), without_volatile(local_report[key]),
                             f"{key!r} of the Slurm campaign differs from the local one's "
                             f"(with {sorted(VOLATILE_KEYS)} dropped)")
        self.assertEqual(without_volatile(slurm_report), without_volatile(local_report))


if __name__ == "__main__":
    unittest.main()
