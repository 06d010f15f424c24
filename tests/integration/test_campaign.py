# SPDX-License-Identifier: MIT
"""Campaigns (docs/campaigns.md) with the unchanged balance_pid on the robot: `hil run --set`
changes any scenario key and records it; a 3 x 4 sweep is 12 numbered runs whose replay commands
reproduce their files byte for byte; a campaign killed halfway (SIGINT, or SIGKILL of the
executor) is finished by a second invocation without running any complete run again, with the
same report as an uninterrupted one; --index from the three engines' variables selects the same
chunk; the exit codes say executed / invalid / infrastructure; the exported Slurm, Kubernetes and
GNU parallel files carry the contract (the parallel one is run for real when GNU parallel is
installed)."""
import json
import os
import shlex
import shutil
import signal
import subprocess
import tempfile
import time
import unittest

from hil_harness import BIN, HIL, SRC

ROBOT = os.path.join(SRC, "scenarios", "balance_robot.toml")
RUN_FILES = ("trace.csv", "events.jsonl", "bus.pcapng", "scenario.toml")


def hil(*args, env=None, timeout=600, cwd=None):
    e = dict(os.environ)
    for k in ("SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX", "PARALLEL_SEQ"):
        e.pop(k, None)
    e.update(env or {})
    return subprocess.run([HIL, *args], capture_output=True, text=True, timeout=timeout, env=e, cwd=cwd)


def comparable(report):
    """A report without what depends on where and when it ran."""
    out = json.loads(json.dumps(report))
    for r in out["runs"]:
        r.pop("run_directory", None)
        r.pop("replay", None)
    for m in out["metrics"].values():
        m["worst"].pop("replay", None)
    out.pop("plan", None)
    return out


def complete_runs(out):
    """Complete run directories, as the executor counts them: summary.json holds a final verdict
    and the manifest records it (written once the run ended), with summary.json's bytes."""
    done = {}
    runs = os.path.join(out, "runs")
    for name in sorted(os.listdir(runs)) if os.path.isdir(runs) else []:
        path = os.path.join(runs, name, "summary.json")
        try:
            with open(path, "rb") as f:
                data = f.read()
            with open(os.path.join(runs, name, "manifest.json")) as f:
                recorded = "verdict" in json.load(f)
            if json.loads(data)["verdict"]["result"] in ("PASS", "FAIL", "INVALID") and recorded:
                done[name] = (data, os.stat(path).st_mtime_ns)
        except (OSError, ValueError, KeyError):
            pass
    return done


def wait_no_process_mentions(text, timeout=30):
    """Waits until no process has `text` in its command line (the runs of a killed executor
    stop on their parent-death signal and write their files)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        busy = False
        for pid in os.listdir("/proc"):
            if not pid.isdigit():
                continue
            try:
                with open("/proc/%s/cmdline" % pid, "rb") as f:
                    if text.encode() in f.read():
                        busy = True
                        break
            except OSError:
                pass
        if not busy:
            return
        time.sleep(0.02)
    raise AssertionError("processes of %s still running after %d s" % (text, timeout))


class CampaignTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="hil-campaign-")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def plan(self, body, name="plan.toml"):
        path = os.path.join(self.tmp, name)
        with open(path, "w") as f:
            f.write('[campaign]\nscenario = "%s"\nseed = 3\n%s' % (ROBOT, body))
        return path

    SWEEP_3x4 = (
        '[[sweep]]\nkey = "plant.params.initial_tilt_deg"\nvalues = [2.0, 6.0, 10.0]\n'
        '[[sweep]]\nkey = "time.call_cost_us"\nvalues = [5.0, 50.0, 500.0, 5000.0]\n'
    )

    def test_set_changes_any_key_and_is_recorded(self):
        out = os.path.join(self.tmp, "r")
        r = hil("run", ROBOT, "--out", out, "--set", "plant.params.initial_tilt_deg=12",
                "--set", "device[md25].options.battery_open_circuit_v=11.1", "--set", "run.duration_s=3")
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)  # 12 degrees: it falls
        with open(os.path.join(out, "summary.json")) as f:
            s = json.load(f)
        self.assertEqual(s["provenance"]["overrides"]["set"], [
            "plant.params.initial_tilt_deg=12", "device[md25].options.battery_open_circuit_v=11.1",
            "run.duration_s=3"])
        self.assertAlmostEqual(s["metrics"]["max_abs_tilt_deg"], 60.0)
        self.assertAlmostEqual(s["duration_s"], 3.0)
        with open(os.path.join(out, "scenario.toml")) as f:
            text = f.read()
        self.assertIn("initial_tilt_deg = 12.0", text)
        self.assertIn("battery_open_circuit_v = 11.1", text)
        # The same grammar in every command that reads a scenario.
        r = hil("check", ROBOT, "--set", "plant.params.initial_tilt_degg=1")
        self.assertEqual(r.returncode, 2)
        self.assertIn("--set plant.params.initial_tilt_degg:1:5: key 'plant.params.initial_tilt_degg': "
                      "unknown key (did you mean \"initial_tilt_deg\"?)", r.stderr)
        r = hil("signals", ROBOT, "--set", "device.md26.options.x=1")
        self.assertEqual(r.returncode, 2)
        self.assertIn('has no [[device]] with name = "md26" (did you mean "md25"?); it has: md25, imu',
                      r.stderr)
        r = hil("check", ROBOT, "--set", 'assert["never falls"].no_event=')
        self.assertEqual(r.returncode, 2, r.stderr)
        r = hil("check", ROBOT, "--set", "plant.type.x=1")
        self.assertIn("'plant.type' is a value", r.stderr)
        r = hil("check", ROBOT, "--set", "noequals")
        self.assertIn('--set "noequals": expected KEY=VALUE', r.stderr)
        r = hil("run", ROBOT, "--out", os.path.join(self.tmp, "bad"), "--set", "run.duration_s=-1")
        self.assertEqual(r.returncode, 2)
        self.assertIn("--set run.duration_s:1:5: key 'run.duration_s'", r.stderr)

    def test_sweep_is_twelve_numbered_runs_each_replayed_byte_for_byte(self):
        plan = self.plan(self.SWEEP_3x4)
        listing = hil("campaign", "list", plan)
        self.assertEqual(listing.returncode, 0, listing.stderr)
        lines = listing.stdout.splitlines()
        self.assertIn("12 run(s) = 1 case(s) x 3 (plant.params.initial_tilt_deg) x 4 (time.call_cost_us)",
                      lines[0])
        self.assertEqual([l.split()[0] for l in lines[1:]], ["%05d" % i for i in range(12)])
        self.assertIn("plant.params.initial_tilt_deg=6.0", lines[1 + 5])
        self.assertIn("time.call_cost_us=50.0", lines[1 + 5])
        self.assertEqual(hil("campaign", "list", plan).stdout, listing.stdout)  # stable
        as_json = [json.loads(l) for l in hil("campaign", "list", plan, "--json").stdout.splitlines()]
        self.assertEqual([j["index"] for j in as_json], list(range(12)))
        self.assertEqual(len({j["params"]["run.seed"] for j in as_json}), 12)

        out = os.path.join(self.tmp, "c")
        r = hil("campaign", "run", plan, "--out", out, "--jobs", "2")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("12/12 done", r.stderr)
        for i in range(12):
            rd = os.path.join(out, "runs", "%05d" % i)
            with open(os.path.join(rd, "manifest.json")) as f:
                m = json.load(f)
            self.assertEqual(m["index"], i)
            for key in ("plan_sha256", "scenario_sha256", "controller", "hil_version", "seed", "sets"):
                self.assertIn(key, m)
            self.assertEqual(len(m["controller"]["sha256"]), 64)
            self.assertEqual(m["overrides"]["set"], m["sets"])
            with open(os.path.join(rd, "summary.json")) as f:
                self.assertEqual(json.load(f)["provenance"]["seeds"]["run"], m["seed"])
            # The replay command, as written, into a directory of its own.
            replay = shlex.split(m["replay_command"]) + ["--out", os.path.join(self.tmp, "replay%d" % i)]
            self.assertEqual(replay[0], HIL if os.path.isabs(HIL) else replay[0])
            p = subprocess.run(replay, capture_output=True, text=True, timeout=120)
            self.assertIn(p.returncode, (0, 1), p.stderr)
            for name in RUN_FILES:
                with open(os.path.join(rd, name), "rb") as a, \
                        open(os.path.join(self.tmp, "replay%d" % i, name), "rb") as b:
                    self.assertEqual(a.read(), b.read(), "run %d: %s differs from its replay" % (i, name))
        report = hil("campaign", "report", out)
        self.assertEqual(report.returncode, 0, report.stderr)
        self.assertIn("first failing point along each swept axis", report.stdout)
        with open(os.path.join(out, "report.csv")) as f:
            rows = f.read().splitlines()
        self.assertEqual(len(rows), 13)
        # Parameters in plan order, then the seed.
        self.assertTrue(rows[0].startswith("index,group,plant.params.initial_tilt_deg,time.call_cost_us,"
                                           "run.seed,result,causes,"), rows[0])
        # The robot holds 2 degrees at every call cost and falls from 10 degrees at any.
        with open(os.path.join(out, "report.json")) as f:
            rep = json.load(f)
        by_group = {(g["params"]["plant.params.initial_tilt_deg"], g["params"]["time.call_cost_us"]): g
                    for g in rep["groups"]}
        for cost in (5.0, 50.0, 500.0, 5000.0):
            self.assertEqual(by_group[(2.0, cost)]["pass"], 1)
            self.assertEqual(by_group[(10.0, cost)]["fail"], 1)
        ff = [f for f in rep["first_failing"] if f["axis"] == ["plant.params.initial_tilt_deg"]
              and f["held"] == {"time.call_cost_us": 5.0}]
        self.assertEqual(len(ff), 1)
        self.assertEqual(ff[0]["first_failing"], 10.0)
        self.assertEqual(ff[0]["last_passing"], 6.0)

    def interrupted_then_resumed(self, how):
        body = ('[[sweep]]\nkey = "plant.params.initial_tilt_deg"\n'
                'range = { from = 1.0, to = 9.0, step = 0.25 }\n'
                '[monte_carlo]\nn = 2\n[monte_carlo.vary]\n'
                '"time.call_cost_us" = { distribution = "uniform", min = 5.0, max = 200.0 }\n')
        plan = self.plan(body)
        ref = os.path.join(self.tmp, "ref")
        r = hil("campaign", "run", plan, "--out", ref, "--jobs", "2")
        self.assertEqual(r.returncode, 0, r.stderr)
        total = 66
        self.assertEqual(len(complete_runs(ref)), total)

        out = os.path.join(self.tmp, "cut-" + how)
        env = dict(os.environ)
        proc = subprocess.Popen([HIL, "campaign", "run", plan, "--out", out, "--jobs", "2"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                                start_new_session=True)
        deadline = time.monotonic() + 120
        while len(complete_runs(out)) < total // 3 and time.monotonic() < deadline:
            self.assertIsNone(proc.poll(), "the campaign ended before it could be interrupted")
            time.sleep(0.005)
        if how == "ctrl-c":  # the terminal's: SIGINT to the whole process group
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGINT if how == "sigint" else signal.SIGKILL)
        _, err = proc.communicate(timeout=60)
        if how in ("sigint", "ctrl-c"):
            self.assertEqual(proc.returncode, 130, err)
            self.assertIn("run the same command again to finish them", err)
        wait_no_process_mentions(out)
        # The runs stopped with it end INTERRUPTED (or were done), never ERROR.
        for name in os.listdir(os.path.join(out, "runs")):
            try:
                with open(os.path.join(out, "runs", name, "summary.json")) as f:
                    v = json.load(f)["verdict"]["result"]
            except (OSError, ValueError, KeyError):
                continue
            self.assertIn(v, ("PASS", "FAIL", "INVALID", "INTERRUPTED", "INCOMPLETE"), name)
        before = complete_runs(out)
        self.assertLess(len(before), total, "the interruption came too late to test anything")
        self.assertGreater(len(before), 0)
        rep = hil("campaign", "report", out)
        self.assertEqual(rep.returncode, 1)  # incomplete, and says so
        self.assertIn("INCOMPLETE: %d of %d runs have no verdict" % (total - len(before), total), rep.stdout)

        r = hil("campaign", "run", plan, "--out", out, "--jobs", "2")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("(%d already)" % len(before), r.stderr)
        after = complete_runs(out)
        self.assertEqual(len(after), total)
        for name, (data, mtime) in before.items():  # not one of them executed again
            self.assertEqual(after[name], (data, mtime), name)
        a = hil("campaign", "report", ref, "--json")
        b = hil("campaign", "report", out, "--json")
        self.assertEqual(a.returncode, 0)
        self.assertEqual(b.returncode, 0)
        self.assertEqual(comparable(json.loads(a.stdout)), comparable(json.loads(b.stdout)))
        # And a third invocation has nothing left to do.
        r = hil("campaign", "run", plan, "--out", out)
        self.assertEqual(r.returncode, 0)
        self.assertIn("%d/%d done (%d already)" % (total, total, total), r.stderr)

    def test_ctrl_c_then_resume(self):
        self.interrupted_then_resumed("sigint")

    def test_ctrl_c_to_the_process_group_then_resume(self):
        self.interrupted_then_resumed("ctrl-c")

    def test_kill_9_of_the_executor_then_resume(self):
        self.interrupted_then_resumed("sigkill")

    def test_two_executors_on_one_campaign_run_each_run_once(self):
        plan = self.plan('[[sweep]]\nkey = "plant.params.initial_tilt_deg"\n'
                         'range = { from = 1.0, to = 6.5, step = 0.25 }\n')
        out = os.path.join(self.tmp, "two")
        procs = [subprocess.Popen([HIL, "campaign", "run", plan, "--out", out, "--jobs", "1"],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for _ in range(2)]
        executed = 0
        for p in procs:
            _, err = p.communicate(timeout=300)
            self.assertEqual(p.returncode, 0, err)
            last = [l for l in err.splitlines() if "/23 done" in l][-1]
            done = int(last.split("hil campaign: ")[1].split("/")[0])
            already = int(last.split("(")[1].split(" already")[0]) if "already)" in last else 0
            executed += done - already
        self.assertEqual(len(complete_runs(out)), 23)
        self.assertEqual(executed, 23)  # each run by one of the two

    def test_controller_arguments_and_a_changed_rig(self):
        # A matrix of two controllers, one with flags: the replay command passes them on.
        plan = self.plan('[[matrix]]\ncommand = [["balance_pid"], ["balance_pid", "--controller", "fopid"]]\n'
                         '[[sweep]]\nkey = "plant.params.initial_tilt_deg"\nvalues = [0.5]\n')
        out = os.path.join(self.tmp, "ctl")
        r = hil("campaign", "run", plan, "--out", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(out, "runs", "00001", "manifest.json")) as f:
            m = json.load(f)
        self.assertEqual(m["params"]["case.command"], "balance_pid --controller fopid")
        self.assertTrue(m["replay_command"].endswith(" -- balance_pid --controller fopid"))
        replay = shlex.split(m["replay_command"])
        cut = replay.index("--")
        replay = replay[:cut] + ["--out", os.path.join(self.tmp, "ctl-replay")] + replay[cut:]
        p = subprocess.run(replay, capture_output=True, text=True, timeout=120)
        self.assertIn(p.returncode, (0, 1), p.stderr)
        for name in RUN_FILES:
            with open(os.path.join(out, "runs", "00001", name), "rb") as a, \
                    open(os.path.join(self.tmp, "ctl-replay", name), "rb") as b:
                self.assertEqual(a.read(), b.read(), name)
        # A run file damaged after the run: the run is executed again, and only it.
        os.remove(os.path.join(out, "runs", "00000", "trace.csv"))
        r = hil("campaign", "run", plan, "--out", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("2/2 done (1 already)", r.stderr)
        # The scenario changed since the campaign began: refused, not mixed in.
        scenario = os.path.join(self.tmp, "rig.toml")
        shutil.copy(ROBOT, scenario)
        plan2 = os.path.join(self.tmp, "plan2.toml")
        with open(plan2, "w") as f:
            f.write('[campaign]\nscenario = "rig.toml"\n[[sweep]]\nkey = "plant.params.initial_tilt_deg"\n'
                    'values = [1.0, 2.0]\n')
        out2 = os.path.join(self.tmp, "edit")
        r = hil("campaign", "run", plan2, "--out", out2, "--chunk", "1", "--index", "0")
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(scenario, "a") as f:
            f.write("# edited\n")
        r = hil("campaign", "run", plan2, "--out", out2)
        self.assertEqual(r.returncode, 2)
        self.assertIn("case 0's scenario file %s (sha256 " % scenario, r.stderr)
        self.assertIn("changed since this campaign began: its runs would mix two rigs", r.stderr)
        # The same plan text elsewhere, with other scenarios: refused too.
        os.makedirs(os.path.join(self.tmp, "other"))
        shutil.copy(ROBOT, os.path.join(self.tmp, "other", "rig.toml"))
        shutil.copy(plan2, os.path.join(self.tmp, "other", "plan2.toml"))
        r = hil("campaign", "run", os.path.join(self.tmp, "other", "plan2.toml"), "--out", out2)
        self.assertEqual(r.returncode, 2)
        self.assertIn("with other scenarios or commands", r.stderr)
        # A summary.json left by an earlier attempt is not taken for a new attempt's verdict: run 1
        # damaged, its controller gone, the retry is refused, not counted as the old PASS.
        ctl = os.path.join(self.tmp, "ctl-copy")
        shutil.copy(os.path.join(BIN, "balance_pid"), ctl)
        ctl2 = ctl + "-2"  # byte-identical: a second program on a swept command
        shutil.copy(ctl, ctl2)
        plan4 = self.plan('[[sweep]]\nkey = "run.command"\nvalues = [["%s"], ["%s"]]\n' % (ctl, ctl2), "plan4.toml")
        out4 = os.path.join(self.tmp, "twoprog")
        self.assertEqual(hil("campaign", "run", plan4, "--out", out4).returncode, 0)
        rep = hil("campaign", "report", out4)
        self.assertEqual(rep.returncode, 0, rep.stdout)
        self.assertNotIn("MIXED", rep.stdout)  # two programs are not one changed program
        # Run 1 damaged and its program gone: the retry is refused, and the old summary.json is
        # not taken for its verdict.
        os.remove(os.path.join(out4, "runs", "00001", "trace.csv"))
        os.rename(ctl2, ctl2 + ".away")
        r = hil("campaign", "run", plan4, "--out", out4)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("1 run(s) refused", r.stderr)
        rep = json.loads(hil("campaign", "report", out4, "--json").stdout)
        self.assertEqual(rep["runs"][1]["result"], "REFUSED")
        self.assertEqual(rep["counts"]["pass"], 1)
        os.rename(ctl2 + ".away", ctl2)
        self.assertEqual(hil("campaign", "run", plan4, "--out", out4).returncode, 0)
        # A run directory copied over another is not counted as that run.
        shutil.rmtree(os.path.join(out4, "runs", "00001"))
        shutil.copytree(os.path.join(out4, "runs", "00000"), os.path.join(out4, "runs", "00001"))
        rep = hil("campaign", "report", out4)
        self.assertEqual(rep.returncode, 1)
        self.assertIn("FOREIGN: 1 run directories", rep.stdout)
        r = hil("campaign", "run", plan4, "--out", out4)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("2/2 done (1 already)", r.stderr)
        # A run directory of another plan's campaign is not counted.
        with open(os.path.join(out2, "runs", "00000", "manifest.json")) as f:
            m = json.load(f)
        m["plan_sha256"] = "0" * 64
        with open(os.path.join(out2, "runs", "00000", "manifest.json"), "w") as f:
            json.dump(m, f)
        rep = hil("campaign", "report", out2)
        self.assertEqual(rep.returncode, 1)
        self.assertIn("FOREIGN: 1 run directories hold another plan's or another run's files", rep.stdout)
        self.assertIn("0 pass, 0 fail", rep.stdout)

    def test_a_worker_gives_each_run_its_own_options_and_figures(self):
        # One worker (--jobs 1) runs them all in one process: a run's options (a controller
        # command, a --set) do not carry over to the next run that lacks them, and its CPU time
        # is its own, not the sum of the worker's runs so far.
        plan = self.plan('[[matrix]]\ncommand = ["balance_pid", "--controller", "fopid"]\n'
                         'set = { "plant.params.initial_tilt_deg" = 1.5 }\n[[matrix]]\n'
                         '[monte_carlo]\nn = 4\n', "options.toml")
        out = os.path.join(self.tmp, "options")
        r = hil("campaign", "run", plan, "--out", out, "--jobs", "1")
        self.assertEqual(r.returncode, 0, r.stderr)
        summaries = []
        for i in range(8):
            with open(os.path.join(out, "runs", "%05d" % i, "summary.json")) as f:
                summaries.append(json.load(f))
        fopid, own = summaries[:4], summaries[4:]
        for s in fopid:
            self.assertEqual(s["controller"]["command"][1:], ["--controller", "fopid"])
            self.assertIn("plant.params.initial_tilt_deg=1.5", s["provenance"]["overrides"]["set"])
        for s in own:
            self.assertEqual(s["controller"]["command"], [os.path.join(BIN, "balance_pid")])
            self.assertFalse([x for x in s["provenance"]["overrides"]["set"]
                              if x.startswith("plant.params.initial_tilt_deg")])
            with open(os.path.join(s["run_directory"], "scenario.toml")) as f:
                self.assertIn("initial_tilt_deg = 3.0", f.read())  # the scenario's own
        cpu = [s["controller"]["cpu_s"] for s in summaries]
        self.assertLess(cpu[-1], 3 * cpu[4], cpu)  # summed over 8 runs it would be ~8x
        self.assertLess(cpu[3], 3 * cpu[0], cpu)

    def test_a_killed_worker_leaves_its_run_incomplete_and_its_controller_stopped(self):
        # A worker killed mid-run (kill -9, the OOM killer): its controller is stopped by the
        # executor (the guardian's part), the run has no verdict and is reported as not complete
        # (infrastructure, exit 3), the other runs go on, and the next invocation completes it.
        plan = self.plan('set = { "run.duration_s" = 400.0 }\n[monte_carlo]\nn = 3\n', "long.toml")
        out = os.path.join(self.tmp, "killed")
        proc = subprocess.Popen([HIL, "campaign", "run", plan, "--out", out, "--jobs", "1"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

        def children(pid):
            try:
                with open("/proc/%d/task/%d/children" % (pid, pid)) as f:
                    return [int(x) for x in f.read().split()]
            except OSError:
                return []

        def comm(pid):
            try:
                with open("/proc/%d/comm" % pid) as f:
                    return f.read().strip()
            except OSError:
                return ""

        deadline = time.monotonic() + 60
        worker = controller = None
        while controller is None and time.monotonic() < deadline:
            for w in children(proc.pid):
                for c in children(w):
                    if comm(c) == "balance_pid":
                        worker, controller = w, c
            time.sleep(0.002)
        self.assertIsNotNone(controller, "no run's controller seen")
        os.kill(worker, signal.SIGKILL)
        _, err = proc.communicate(timeout=120)

        def gone(pid):
            try:
                with open("/proc/%d/stat" % pid) as f:
                    return f.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")
            except OSError:
                return True

        deadline = time.monotonic() + 10
        while not gone(controller) and time.monotonic() < deadline:
            time.sleep(0.01)
        self.assertTrue(gone(controller), "the killed worker's controller still runs")
        self.assertEqual(proc.returncode, 3, err)
        self.assertIn("did not complete (exit 137, verdict INCOMPLETE)", err)
        self.assertIn("1 run(s) did not complete (infrastructure)", err)
        self.assertEqual(len(complete_runs(out)), 2)  # the others went on
        before = complete_runs(out)
        r = hil("campaign", "run", plan, "--out", out, "--jobs", "1")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("3/3 done (2 already)", r.stderr)
        after = complete_runs(out)
        for name, v in before.items():
            self.assertEqual(after[name], v)

    def test_plan_keys_are_checked_against_the_scenario_before_any_run(self):
        plan = self.plan('[[sweep]]\nkey = "plant.params.initial_tilt_degg"\nvalues = [1.0, 2.0]\n')
        for cmd in ("list", "run"):
            r = hil("campaign", cmd, plan, "--out", os.path.join(self.tmp, "typo")) if cmd == "run" \
                else hil("campaign", cmd, plan)
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("plan.toml:5:7: key 'sweep[0].key': %s refuses it (run 0, the first of case 0): "
                          "--set plant.params.initial_tilt_degg:1:5: key 'plant.params.initial_tilt_degg': "
                          "unknown key (did you mean \"initial_tilt_deg\"?)" % ROBOT, r.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "typo", "runs", "00000")))
        # A table value merges into the table, as extends does: the other parameters stay.
        out = os.path.join(self.tmp, "merge")
        r = hil("run", ROBOT, "--out", out, "--set", "plant.params={initial_tilt_deg = 3.0}")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        with open(os.path.join(out, "scenario.toml")) as f:
            self.assertIn("hold_s = 0.29999999999999999", f.read())  # the base's 0.3
        r = hil("check", ROBOT, "--set", "plant.params.initial_tilt_deg=3.0\nhold_s = 99")
        self.assertEqual(r.returncode, 2)
        self.assertIn("the value holds a line break", r.stderr)

    def test_index_from_each_engine_selects_the_same_chunk(self):
        plan = self.plan(self.SWEEP_3x4)
        chunks = {}
        for label, args, env in (
                ("index", ["--index", "1"], {}),
                ("slurm", [], {"SLURM_ARRAY_TASK_ID": "1"}),
                ("k8s", [], {"JOB_COMPLETION_INDEX": "1"}),
                ("parallel", [], {"PARALLEL_SEQ": "2"})):
            out = os.path.join(self.tmp, label)
            r = hil("campaign", "run", plan, "--out", out, "--chunk", "4", *args, env=env)
            self.assertEqual(r.returncode, 0, r.stderr)
            chunks[label] = sorted(complete_runs(out))
        self.assertEqual(chunks["index"], ["00004", "00005", "00006", "00007"])
        for label in ("slurm", "k8s", "parallel"):
            self.assertEqual(chunks[label], chunks["index"], label)
        # --count 3 cuts the same chunks.
        out = os.path.join(self.tmp, "count")
        r = hil("campaign", "run", plan, "--out", out, "--count", "3", "--index", "1")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(sorted(complete_runs(out)), chunks["index"])
        # --count N makes exactly N chunks that cover every run once: 12 runs in 5 (2, 2, 3, 2, 3)
        # and in 14 (two empty).
        for n in (5, 14):
            out = os.path.join(self.tmp, "count%d" % n)
            for i in range(n):
                r = hil("campaign", "run", plan, "--out", out, "--count", str(n), "--index", str(i))
                self.assertEqual(r.returncode, 0, r.stderr)
            self.assertEqual(sorted(complete_runs(out)), ["%05d" % i for i in range(12)])
        # Two engines' variables: ambiguous, refused.
        r = hil("campaign", "run", plan, "--out", os.path.join(self.tmp, "amb"), "--chunk", "4",
                env={"SLURM_ARRAY_TASK_ID": "0", "PARALLEL_SEQ": "2"})
        self.assertEqual(r.returncode, 2)
        self.assertIn("are all set: which engine's index is this chunk's? Give --index", r.stderr)

    def test_exit_codes(self):
        plan = self.plan(self.SWEEP_3x4)
        out = os.path.join(self.tmp, "x")
        # Invalid: an index beyond the chunks, a chunk without an index, a bad plan, a value the
        # scenario refuses, another plan in the same directory.
        r = hil("campaign", "run", plan, "--out", out, "--chunk", "4", "--index", "3")
        self.assertEqual(r.returncode, 2)
        self.assertIn("index 3 (from --index) is outside the plan's chunks 0..2", r.stderr)
        r = hil("campaign", "run", plan, "--out", out, "--chunk", "4")
        self.assertEqual(r.returncode, 2)
        self.assertIn("give --index, or run under a Slurm array", r.stderr)
        bad = self.plan('[[sweep]]\nkey = "plant.params.initial_tilt_deg"\nvalue = [1]\n', "bad.toml")
        r = hil("campaign", "run", bad, "--out", out)
        self.assertEqual(r.returncode, 2)
        self.assertIn("bad.toml:6:9: key 'sweep[0].value': unknown key (did you mean \"values\"?)", r.stderr)
        refused = self.plan('[[sweep]]\nkey = "plant.params.initial_tilt_deg"\nvalues = [2.0, 500.0]\n',
                            "refused.toml")
        r = hil("campaign", "run", refused, "--out", os.path.join(self.tmp, "refused"), "--jobs", "1")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("run 1 is invalid (hil run exit 2)", r.stderr)
        self.assertIn("initial_tilt_deg", r.stderr)
        self.assertIn("1 run(s) refused by hil run as invalid", r.stderr)
        self.assertEqual(sorted(complete_runs(os.path.join(self.tmp, "refused"))), ["00000"])  # the other ran
        rep = hil("campaign", "report", os.path.join(self.tmp, "refused"), "--json")
        self.assertEqual(rep.returncode, 1)  # not complete: a run has no verdict
        rep = json.loads(rep.stdout)
        self.assertEqual(rep["counts"], {"pass": 1, "fail": 0, "invalid": 0, "refused": 1, "missing": 0})
        self.assertEqual(rep["runs"][1]["result"], "REFUSED")
        self.assertIn("initial_tilt_deg", rep["runs"][1]["refused"])
        self.assertEqual([g["refused"] for g in rep["groups"]], [0, 1])
        r = hil("campaign", "run", plan, "--out", os.path.join(self.tmp, "refused"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("holds the campaign of another plan", r.stderr)
        # Infrastructure: a run directory that cannot be made (a file in its place); the others
        # are executed, and the next invocation, the obstacle gone, completes the campaign.
        os.makedirs(os.path.join(out, "runs"))
        with open(os.path.join(out, "runs", "00003"), "w") as f:
            f.write("in the way")
        r = hil("campaign", "run", plan, "--out", out)
        self.assertEqual(r.returncode, 3, r.stderr)
        self.assertIn("run 3:", r.stderr)
        self.assertEqual(len(complete_runs(out)), 11)
        os.remove(os.path.join(out, "runs", "00003"))
        r = hil("campaign", "run", plan, "--out", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("12/12 done (11 already)", r.stderr)
        # Executed, whatever the verdicts: 5 of these 12 runs fail.
        self.assertEqual(hil("campaign", "report", out).returncode, 0)

    def test_exported_files_carry_the_contract(self):
        plan = self.plan(self.SWEEP_3x4)
        out = os.path.join(self.tmp, "e")
        r = hil("campaign", "export", plan, "--slurm", "--out", out, "--chunk", "5", "--throttle", "2")
        self.assertEqual(r.returncode, 0, r.stderr)
        sbatch = r.stdout.strip()
        self.assertEqual(sbatch, os.path.join(out, "campaign.sbatch"))
        with open(sbatch) as f:
            text = f.read()
        self.assertIn("#SBATCH --array=0-2%2\n", text)  # 12 runs in chunks of 5: 0, 1, 2
        self.assertIn("#SBATCH --output=%s/logs/%%A_%%a.out\n" % out, text)
        self.assertIn(' campaign run %s --out %s --chunk 5 --index "$SLURM_ARRAY_TASK_ID" --jobs 1\n'
                      % (plan, out), text)
        # An #SBATCH line cannot carry a space; a % is doubled.
        r = hil("campaign", "export", plan, "--slurm", "--out", os.path.join(self.tmp, "a b"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("which an #SBATCH line cannot carry", r.stderr)
        r = hil("campaign", "export", plan, "--slurm", "--out", os.path.join(self.tmp, "p%j"))
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(r.stdout.strip()) as f:
            self.assertIn("#SBATCH --output=%s/p%%%%j/logs/%%A_%%a.out\n" % self.tmp, f.read())
        r = hil("campaign", "export", plan, "--slurm", "--out", out, "--chunk", "0")
        self.assertEqual(r.returncode, 2)
        self.assertTrue(os.path.isdir(os.path.join(out, "logs")))  # Slurm does not create it

        import yaml  # python3-yaml
        r = hil("campaign", "export", plan, "--k8s", "--out", out, "--chunk", "5", "--image", "reg/hil:1")
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(r.stdout.strip()) as f:
            job = yaml.safe_load(f)
        self.assertEqual(job["kind"], "Job")
        spec = job["spec"]
        self.assertEqual(spec["completionMode"], "Indexed")
        self.assertEqual(spec["completions"], 3)
        self.assertGreaterEqual(spec["backoffLimitPerIndex"], 1)
        rules = spec["podFailurePolicy"]["rules"]
        self.assertIn({"action": "FailIndex",
                       "onExitCodes": {"containerName": "hil", "operator": "In", "values": [2]}}, rules)
        pod = spec["template"]["spec"]
        self.assertEqual(pod["restartPolicy"], "Never")  # required by podFailurePolicy
        c = pod["containers"][0]
        self.assertEqual(c["name"], "hil")
        self.assertEqual(c["image"], "reg/hil:1")
        self.assertEqual(c["command"][:4], ["hil", "campaign", "run", plan])
        self.assertIn("--chunk", c["command"])
        # The index from the variable Kubernetes expands in the command.
        self.assertEqual(c["command"][c["command"].index("--index") + 1], "$(JOB_COMPLETION_INDEX)")
        env = {e["name"]: e for e in c["env"]}
        self.assertEqual(env["JOB_COMPLETION_INDEX"]["valueFrom"]["fieldRef"]["fieldPath"],
                         "metadata.annotations['batch.kubernetes.io/job-completion-index']")
        self.assertEqual(c["volumeMounts"][0]["mountPath"], self.tmp)

        # GNU parallel, run for real, into a directory whose name needs quoting.
        out = os.path.join(self.tmp, "it's a \"dir\" \u00fc")
        r = hil("campaign", "export", plan, "--parallel", "--out", out, "--chunk", "5")
        self.assertEqual(r.returncode, 0, r.stderr)
        script = r.stdout.strip()
        with open(script) as f:
            text = f.read()
        self.assertIn("seq 0 2 | parallel -q ", text)
        self.assertIn(" --index {} --jobs 1\n", text)
        if shutil.which("parallel") is None:
            if os.environ.get("HIL_NO_SKIP"):
                self.fail("GNU parallel is not installed (scripts/setup.sh installs it)")
            self.skipTest("GNU parallel is not installed")
        # Inside a Slurm job too (the index is the script's, not the environment's).
        p = subprocess.run(["sh", script], capture_output=True, text=True, timeout=300,
                           env=dict(os.environ, SLURM_ARRAY_TASK_ID="0"))
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertEqual(len(complete_runs(out)), 12)
        with open(os.path.join(out, "parallel.joblog")) as f:
            self.assertEqual(len(f.read().splitlines()), 4)  # a header and 3 jobs


if __name__ == "__main__":
    unittest.main()
