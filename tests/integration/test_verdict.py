# SPDX-License-Identifier: MIT
"""The run verdict (docs/verdict.md): every false PASS of issue #12 now fails with its cause, the
exit codes, one-shot programs, unique run directories, binaries the bridge cannot reach."""
import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
import time
import unittest

import pcapng

from hil_harness import BIN, HIL, SRC, free_tcp_port, wait_connectable

SCENARIOS = os.path.join(SRC, "scenarios")
PROBE = os.path.join(os.path.dirname(__file__), "scenarios", "probe.toml")
ONE_SHOT = os.path.join(os.path.dirname(__file__), "scenarios", "probe_one_shot.toml")


def hil(*args, cwd=None, timeout=120):
    return subprocess.run([HIL, "--log-level", "warn", *args], capture_output=True, text=True, timeout=timeout, cwd=cwd)


def summary_of(out):
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


class VerdictTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-verdict-")
        self.out = os.path.join(self.tmp.name, "run")

    def tearDown(self):
        self.tmp.cleanup()

    def write(self, name, text):
        path = os.path.join(self.tmp.name, name)
        with open(path, "w") as f:
            f.write(text)
        return path

    def run_probe(self, *probe_args, scenario=PROBE, engine="in-process", time="scenario", out=None):
        out = out or self.out
        r = hil("run", scenario, "--out", out, "--engine", engine, "--time", time, "--",
                os.path.join(BIN, "verdict_probe"), *probe_args)
        return r, summary_of(out)

    def assert_verdict(self, r, s, result, how, code):
        self.assertEqual(s["verdict"]["result"], result, json.dumps(s["verdict"], indent=1) + r.stdout + r.stderr)
        self.assertEqual(s["verdict"].get("how"), how, json.dumps(s["verdict"], indent=1))
        self.assertEqual(r.returncode, code, r.stdout + r.stderr)
        self.assertEqual(s["verdict"]["exit_code"], code)
        self.assertEqual(s["passed"], result == "PASS")
        self.assertIn("result: " + result, r.stdout)

    # --- the false PASSes of issue #12 -------------------------------------------------------

    def test_extending_the_published_pid_with_one_assertion_keeps_the_base_assertions_and_fails(self):
        child = self.write("e.toml", f'extends = "{SCENARIOS}/balance_robot_published_pid.toml"\n'
                                     '[[assert]]\nname = "stays near"\nsignal = "plant.x_m"\nabs = true\nmax = 100.0\n')
        r = hil("run", child, "--out", self.out)
        s = summary_of(self.out)
        self.assertEqual([a["name"] for a in s["assertions"]], ["never falls", "|tilt| <= 5 deg for t >= 2 s", "stays near"])
        self.assert_verdict(r, s, "FAIL", "assertion_failed", 1)
        self.assertIn("never falls", s["verdict"]["why"])
        self.assertIn("fell", s["assertions"][0]["detail"])

    def test_a_misspelled_event_kind_is_an_invalid_scenario(self):
        child = self.write("e.toml", f'extends = "{SCENARIOS}/balance_robot.toml"\n'
                                     '[[assert]]\nname = "x"\nno_event = "falls"\n')
        for cmd in (["check", child], ["run", child, "--out", self.out]):
            r = hil(*cmd)
            self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
            self.assertIn(f"{child}:4:12: key 'no_event'", r.stderr)
            self.assertIn('did you mean "fell"?', r.stderr)
        self.assertFalse(os.path.exists(self.out))  # nothing was run

    def test_fell_on_a_plant_that_cannot_fall_is_an_invalid_scenario(self):
        child = self.write("e.toml", f'extends = "{SCENARIOS}/balance_robot_linear_thesis.toml"\n'
                                     '[[assert]]\nname = "x"\nno_event = "fell"\n')
        r = hil("check", child)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("could never fail", r.stderr)

    def test_an_unknown_signal_is_found_by_hil_check(self):
        child = self.write("e.toml", f'extends = "{SCENARIOS}/balance_robot.toml"\n'
                                     '[[assert]]\nname = "x"\nsignal = "plant.tilt_dg"\nmax = 1.0\n')
        r = hil("check", child)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn(f"{child}:4:10: key 'signal': no signal \"plant.tilt_dg\"", r.stderr)
        self.assertIn('did you mean "plant.tilt_deg"?', r.stderr)

    def test_a_controller_exiting_3_early_fails_in_both_engines(self):
        for engine in ("in-process", "served"):
            with self.subTest(engine=engine):
                r, s = self.run_probe("--until", "1.1", "--then", "exit:3", engine=engine,
                                      out=os.path.join(self.tmp.name, engine))
                self.assert_verdict(r, s, "FAIL", "controller_failed", 1)
                self.assertIn("exited with status 3 at t = 1.1", s["verdict"]["why"])
                self.assertEqual(s["controller"]["exit_code"], 3)

    def test_a_controller_killed_by_sigsegv_fails_in_both_engines_and_both_time_modes(self):
        for engine in ("in-process", "served"):
            for time in ("virtual", "wall"):
                with self.subTest(engine=engine, time=time):
                    r, s = self.run_probe("--until", "0.5", "--then", "segv", engine=engine, time=time,
                                          out=os.path.join(self.tmp.name, engine + time))
                    self.assert_verdict(r, s, "FAIL", "controller_killed", 1)
                    self.assertIn("was killed by SIGSEGV", s["verdict"]["why"])
                    self.assertEqual(s["controller"]["signal"], "SIGSEGV")
                    # The run's files were finished before the signal's default action (in-process:
                    # the bridge's fatal-signal handler): results to 0.5 s, every file complete.
                    self.assertIn("assertions", s)
                    self.assertAlmostEqual(s["engine_time_s"], 0.5, delta=0.05)
                    for name, f in s["files"].items():
                        self.assertTrue(f["complete"], (name, f))

    def test_a_controller_that_exits_0_before_the_end_ended_early(self):
        r, s = self.run_probe("--until", "2.5", "--then", "exit:0")
        self.assert_verdict(r, s, "FAIL", "ended_early", 1)
        self.assertIn("at t = 2.5", s["verdict"]["why"])

    def test_a_controller_that_ends_with__exit_still_leaves_the_engines_results(self):
        r, s = self.run_probe("--until", "1.0", "--then", "_exit:0")
        self.assert_verdict(r, s, "FAIL", "ended_early", 1)
        self.assertTrue(s["files"]["trace.csv"]["complete"], s["files"])  # finalised before _exit
        self.assertIn("assertions", s)

    def test_a_well_behaved_controller_passes_and_the_summary_has_its_provenance(self):
        r, s = self.run_probe()
        self.assert_verdict(r, s, "PASS", None, 0)
        p = s["provenance"]
        self.assertRegex(p["hil_version"], r"^\d+\.\d+\.\d+$")
        self.assertRegex(p["hil_commit"], r"^([0-9a-f]{40}(-dirty)?|unknown)$")
        self.assertEqual(len(p["scenario_sha256"]), 64)
        self.assertEqual([os.path.basename(f["path"]) for f in p["scenario_files"]], ["probe.toml", "md25_bench.toml"])
        self.assertEqual(p["controller"]["path"], os.path.realpath(os.path.join(BIN, "verdict_probe")))
        self.assertEqual(len(p["controller"]["sha256"]), 64)
        self.assertEqual(p["seeds"]["run"], 1)
        self.assertEqual(p["overrides"]["run.command"][0], os.path.join(BIN, "verdict_probe"))
        self.assertIn("kernel", p["host"])
        v = hil("--version")
        self.assertEqual(v.returncode, 0)
        self.assertIn(p["hil_commit"], v.stdout)

    def test_a_controller_ignoring_sigint_and_sigterm_did_not_stop(self):
        r, s = self.run_probe("--until", "0", "--then", "ignore")
        self.assert_verdict(r, s, "FAIL", "did_not_stop", 1)
        self.assertEqual([x["signal"] for x in s["bridge"]["stop_signals"]], ["SIGINT", "SIGTERM", "SIGKILL"])

    def test_a_controller_that_never_uses_a_device_tested_nothing(self):
        for engine in ("in-process", "served"):
            with self.subTest(engine=engine):
                r, s = self.run_probe("--idle", engine=engine, out=os.path.join(self.tmp.name, engine))
                self.assert_verdict(r, s, "FAIL", "idle", 1)
                self.assertIn("no I2C transfer and no DAQmx request", s["verdict"]["why"])
        allowed = self.write("allowed.toml", f'extends = "{PROBE}"\n[run]\nrequire_device_use = false\n')
        r, s = self.run_probe("--idle", scenario=allowed, out=self.out + "-allowed")
        self.assert_verdict(r, s, "PASS", None, 0)

    def test_a_program_that_never_calls_the_bridge_fails_without_assertions_too(self):
        # No assertion to miss and no engine started: before, nothing was left to fail (PASS).
        bare = self.write("bare.toml", f'extends = "{PROBE}"\n[[assert]]\nname = "battery above 10 V"\nremove = true\n'
                                       '[run]\nduration_s = 1.0\n')
        for engine in ("in-process", "served"):
            with self.subTest(engine=engine, program="true"):
                out = os.path.join(self.tmp.name, "true-" + engine)
                r = hil("run", bare, "--out", out, "--engine", engine, "--time", "wall", "--", "/bin/true")
                s = summary_of(out)
                self.assert_verdict(r, s, "FAIL", "ended_early", 1)
                self.assertIn("idle", [c["how"] for c in s["verdict"]["causes"]])
            with self.subTest(engine=engine, program="sleep"):
                out = os.path.join(self.tmp.name, "sleep-" + engine)
                r = hil("run", bare, "--out", out, "--engine", engine, "--time", "wall", "--", "/bin/sleep", "30")
                s = summary_of(out)
                self.assert_verdict(r, s, "FAIL", "idle", 1)

    def test_a_wrapper_whose_probe_hosts_the_in_process_engine_is_not_a_pass(self):
        # `sh -c "i2cget ...; exec CONTROLLER"`: the probe is the first to use a device, so it
        # hosts the in-process engine and ends it when it exits; the controller after it gets
        # ENODEV on every call (wall time: nothing else would stop the run).
        probe = "i2cget -y 1 0x58 13; exec "
        r = hil("run", PROBE, "--out", self.out + "-ctl", "--time", "wall", "--",
                "sh", "-c", probe + os.path.join(BIN, "verdict_probe"))
        s = summary_of(self.out + "-ctl")
        self.assert_verdict(r, s, "INVALID", "refused", 2)
        self.assertIn("used a device while another process of the run hosted the in-process engine", s["verdict"]["why"])
        self.assertEqual(s["bridge"]["foreign_processes"][0]["program"], "verdict_probe")
        # A controller that never notices (ignores its errors): the emulation's early end fails it.
        r = hil("run", PROBE, "--out", self.out + "-sleep", "--time", "wall", "--", "sh", "-c", probe + "sleep 30")
        s = summary_of(self.out + "-sleep")
        self.assert_verdict(r, s, "FAIL", "ended_early", 1)
        # Ended at the probe's exit, long before the 5 s (wall time: how long i2cget takes varies).
        ended = re.search(r"the emulation ended at t = (\d+\.\d+) s of 5 s", s["verdict"]["why"])
        self.assertIsNotNone(ended, s["verdict"]["why"])
        self.assertLess(float(ended.group(1)), 2.5)
        # With --engine served the same wrapper is one client after another, and passes.
        r = hil("run", PROBE, "--out", self.out + "-served", "--time", "wall", "--engine", "served", "--",
                "sh", "-c", probe + os.path.join(BIN, "verdict_probe"))
        self.assert_verdict(r, summary_of(self.out + "-served"), "PASS", None, 0)

    def test_a_program_whose_every_transfer_is_nacked_tested_nothing(self):
        # A wrong address: every transfer NACKed, no device answered. (A wrong bus is idle too.)
        r = hil("run", ONE_SHOT, "--out", self.out, "--", "sh", "-c", "i2cget -y 1 0x50 13; exit 0")
        s = summary_of(self.out)
        self.assert_verdict(r, s, "FAIL", "idle", 1)
        self.assertIn("no device answered: each of the controller's 1 I2C transfer(s) failed", s["verdict"]["why"])

    def test_what_the_controller_starts_and_leaves_behind_is_stopped(self):
        r, s = self.run_probe("--until", "1", "--then", "spawn")
        self.assert_verdict(r, s, "PASS", None, 0)
        spawned = [int(line.split()[1]) for line in r.stdout.splitlines() if line.startswith("spawned ")]
        self.assertEqual(len(spawned), 1, r.stdout)
        self.assertTrue(wait_gone(spawned[0], 5.0), "the controller's sleep outlived the run")
        self.assertIn("left_behind", s["controller"])

    def test_a_program_the_controller_starts_gets_no_second_in_process_engine(self):
        r, s = self.run_probe("--until", "1", "--then", "child")
        # The controller's own run is unharmed, but its child could not open /dev/i2c-1: the run
        # did not emulate what the program does (INVALID, naming the child), not a PASS.
        self.assert_verdict(r, s, "INVALID", "refused", 2)
        self.assertEqual(len(s["bridge"]["foreign_processes"]), 1, s["bridge"])
        self.assertIn("child status 2", r.stdout)
        self.assertIn("another process of this run hosts the in-process engine", r.stderr)
        self.assertIn("--engine served", r.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.out, "bridge.json.owner")))

    def test_a_controller_behind_a_shell_wrapper_is_the_one_that_hosts_the_engine(self):
        r = hil("run", PROBE, "--out", self.out, "--", "/bin/sh", "-c",
                f'"{os.path.join(BIN, "verdict_probe")}"; exit $?')
        s = summary_of(self.out)
        self.assert_verdict(r, s, "PASS", None, 0)
        self.assertGreater(s["engine_time_s"], 4.9)
        self.assertEqual(s["bridge"]["stop_signals"][0]["signal"], "SIGINT")

    def test_the_controller_gets_the_default_sigpipe_although_hil_ignores_it(self):
        # SigIgn of /proc/self/status is a hex mask; SIGPIPE (13) is bit 12.
        r = hil("run", PROBE, "--out", self.out, "--", "/bin/sh", "-c", "grep SigIgn /proc/self/status")
        mask = int(r.stdout.split("SigIgn:")[1].split()[0], 16)
        self.assertEqual(mask & (1 << 12), 0, r.stdout)
        with open(os.path.join(self.tmp.name, "check.sh"), "w") as f:
            f.write("grep SigIgn /proc/self/status\n")
        endpoint = "unix:" + os.path.join(self.tmp.name, "p.sock")
        server = subprocess.Popen([HIL, "--log-level", "warn", "serve", PROBE, "--listen", endpoint],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            wait_connectable(endpoint)
            r = subprocess.run([HIL, "exec", "--connect", endpoint, "--", "/bin/sh", os.path.join(self.tmp.name, "check.sh")],
                               capture_output=True, text=True, timeout=30)
            mask = int(r.stdout.split("SigIgn:")[1].split()[0], 16)
            self.assertEqual(mask & (1 << 12), 0, r.stdout)
        finally:
            server.terminate()
            server.communicate(timeout=30)

    def test_wall_clock_timers_in_virtual_time_are_named_in_the_report(self):
        r, s = self.run_probe("--alarm")
        self.assert_verdict(r, s, "PASS", None, 0)
        notes = [n for n in s["bridge"]["notes"] if "keeps wall-clock time" in n]
        self.assertEqual(len(notes), 1, s["bridge"]["notes"])  # once per process, the first timer named
        self.assertIn("arms alarm()", notes[0])
        self.assertIn("arms alarm(), which keeps wall-clock time", r.stderr)

    def test_a_controller_that_replaces_itself_is_refused_in_process_and_followed_served(self):
        r, s = self.run_probe("--until", "1", "--then", "exec", out=self.out + "-in-process")
        self.assert_verdict(r, s, "INVALID", "refused", 2)
        self.assertIn("replaced itself with /bin/true (execv)", s["verdict"]["why"])
        self.assertIn("--engine served", s["verdict"]["why"])
        self.assertTrue(s["files"]["trace.csv"]["complete"])  # the run's files were finished first
        r, s = self.run_probe("--until", "1", "--then", "exec", engine="served", out=self.out + "-served")
        self.assert_verdict(r, s, "FAIL", "ended_early", 1)  # /bin/true ended the run at t = 1 s, not refused
        self.assertIsNone(s["bridge"]["refused"])

    # --- one-shot programs -------------------------------------------------------------------

    def test_a_one_shot_program_passes_when_it_exits_as_expected_and_fails_otherwise(self):
        r, s = self.run_probe("--until", "1.0", "--then", "exit:0", scenario=ONE_SHOT, out=self.out + "0")
        self.assert_verdict(r, s, "PASS", None, 0)
        r, s = self.run_probe("--until", "1.0", "--then", "exit:1", scenario=ONE_SHOT, out=self.out + "1")
        self.assert_verdict(r, s, "FAIL", "controller_failed", 1)
        self.assertIn("(expected 0)", s["verdict"]["why"])
        r, s = self.run_probe(scenario=ONE_SHOT, out=self.out + "2")
        self.assert_verdict(r, s, "FAIL", "did_not_end", 1)

    # --- what the bridge cannot do -------------------------------------------------------------

    def test_a_static_binary_is_named_before_it_starts(self):
        # (by itself it runs under the seccomp bridge: test_seccomp.py)
        r = hil("run", PROBE, "--out", self.out, "--bridge", "preload", "--",
                os.path.join(BIN, "verdict_probe_static"))
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        self.assertIn("statically linked", r.stderr)
        self.assertIn("LD_PRELOAD cannot reach it", r.stderr)
        self.assertFalse(os.path.exists(self.out))

    def test_set_id_programs_and_a_script_on_a_static_interpreter_are_named_before_they_start(self):
        if os.geteuid() != 0:
            self.skipTest("needs root to give a program another owner")
        setuid = os.path.join(self.tmp.name, "setuid_probe")
        shutil.copy(os.path.join(BIN, "verdict_probe"), setuid)
        os.chown(setuid, 65534, -1)
        os.chmod(setuid, 0o4755)
        setgid = os.path.join(self.tmp.name, "setgid_probe")
        shutil.copy(os.path.join(BIN, "verdict_probe"), setgid)
        os.chown(setgid, -1, 65534)
        os.chmod(setgid, 0o2755)
        script = self.write("on_static.sh", f"#!{os.path.join(BIN, 'verdict_probe_static')} --until 1\n")
        os.chmod(script, 0o755)
        for program, words in ((setuid, "is set-user-ID (owner uid 65534)"), (setgid, "is set-group-ID (gid 65534)"),
                               (script, "verdict_probe_static is statically linked")):
            with self.subTest(program=os.path.basename(program)):
                out = program + "-run"
                r = hil("run", PROBE, "--out", out, "--", program)
                self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
                self.assertIn(words, r.stderr)
                self.assertIn("LD_PRELOAD", r.stderr)
                self.assertFalse(os.path.exists(out))

    def test_a_missing_program_is_named(self):
        r = hil("run", PROBE, "--out", self.out, "--", "no-such-controller-here")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn('cannot find the controller program "no-such-controller-here"', r.stderr)

    # --- run directories ------------------------------------------------------------------------

    def test_ten_parallel_runs_in_the_same_second_get_ten_complete_directories(self):
        procs = [subprocess.Popen([HIL, "--log-level", "warn", "run", PROBE, "--", os.path.join(BIN, "verdict_probe")],
                                  cwd=self.tmp.name, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for _ in range(10)]
        for p in procs:
            out, err = p.communicate(timeout=120)
            self.assertEqual(p.returncode, 0, out + err)
        runs = sorted(os.listdir(os.path.join(self.tmp.name, "runs")))
        self.assertEqual(len(runs), 10, runs)
        # Ten starts span at most a few seconds: names collided and were made unique (-2, -3, …).
        self.assertTrue(any(re.search(r"-\d{8}-\d{6}-\d+$", d) for d in runs), runs)
        for d in runs:
            s = summary_of(os.path.join(self.tmp.name, "runs", d))
            self.assertEqual(s["verdict"]["result"], "PASS", d)
            self.assertTrue(all(f["complete"] for f in s["files"].values()), s["files"])
            self.assertEqual(s["run_directory"], os.path.join(self.tmp.name, "runs", d))

    def test_out_into_a_directory_holding_a_run_needs_force(self):
        r, _ = self.run_probe()
        self.assertEqual(r.returncode, 0)
        r = hil("run", PROBE, "--out", self.out, "--", os.path.join(BIN, "verdict_probe"))
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("is not empty", r.stderr)
        self.assertIn("--force", r.stderr)
        with open(os.path.join(self.out, "mine.txt"), "w") as f:
            f.write("keep me")
        r = hil("run", PROBE, "--out", self.out, "--force", "--", os.path.join(BIN, "verdict_probe"))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.exists(os.path.join(self.out, "mine.txt")))  # only run files replaced

    def test_hil_signals_lists_every_signal_with_its_unit_and_every_event_kind(self):
        r = hil("signals", os.path.join(SCENARIOS, "balance_robot.toml"), "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        j = json.loads(r.stdout)
        units = {s["name"]: s["unit"] for s in j["signals"]}
        self.assertEqual(units["plant.tilt_deg"], "deg")
        self.assertEqual(units["plant.imu_accel_x_mps2"], "m/s^2")
        self.assertEqual(units["md25.battery_v"], "V")
        kinds = {e["source"]: e["kinds"] for e in j["events"]}
        self.assertEqual(kinds["plant"], ["fell"])
        self.assertIn("watchdog_stop", kinds["md25"])
        self.assertIn("bypass_on", kinds["imu"])
        self.assertEqual(kinds["i2c-1"], ["i2c_nack", "i2c_error"])
        r = hil("check", os.path.join(SCENARIOS, "balance_robot_published_pid.toml"))
        self.assertIn("assertions (2):", r.stdout)
        self.assertIn("devices (2):", r.stdout)
        self.assertIn("wires (16):", r.stdout)


if __name__ == "__main__":
    unittest.main()


def children(pid):
    """Direct children of `pid` (from /proc)."""
    out = []
    for task in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{task}/children") as f:
                out += [int(x) for x in f.read().split()]
        except OSError:
            pass
    return out


def cmdline(pid):
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read().split(b"\0")[0].decode()
    except OSError:
        return ""


def alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[1][0] != "Z"
    except OSError:
        return False


def wait_gone(pid, timeout=15.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and alive(pid):
        time.sleep(0.05)
    return not alive(pid)


class RunFilesTest(unittest.TestCase):
    """Whatever ends a run, its directory's files parse and its summary says what happened."""

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-files-")
        self.out = os.path.join(self.tmp.name, "run")

    def tearDown(self):
        self.tmp.cleanup()

    def start(self, *probe_args, engine="in-process", time_mode="virtual", duration="3000", out=None):
        scenario = os.path.join(self.tmp.name, "long.toml")
        with open(scenario, "w") as f:
            f.write(f'extends = "{PROBE}"\n[run]\nduration_s = {duration}\n')
        p = subprocess.Popen([HIL, "--log-level", "warn", "run", scenario, "--out", out or self.out, "--engine", engine,
                              "--time", time_mode, "--", os.path.join(BIN, "verdict_probe"), "--ready", "--work", "100000",
                              *probe_args],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.assertEqual(p.stdout.readline().strip(), "ready")
        controller = [c for c in children(p.pid) if cmdline(c).endswith("verdict_probe")]
        self.assertEqual(len(controller), 1, [cmdline(c) for c in children(p.pid)])
        return p, controller[0]

    def assert_files_parse(self, out):
        import csv
        with open(os.path.join(out, "trace.csv")) as f:
            rows = list(csv.reader(f))
        self.assertGreater(len(rows), 2)
        self.assertTrue(all(len(r) == len(rows[0]) for r in rows), "a torn trace row")
        with open(os.path.join(out, "events.jsonl")) as f:
            for line in f:
                json.loads(line)
        pcapng.records(os.path.join(out, "bus.pcapng"))  # raises on a cut block
        return summary_of(out)

    def test_kill_9_of_the_controller_leaves_whole_files_in_every_engine_and_time_mode(self):
        for engine in ("in-process", "served"):
            for time_mode in ("virtual", "wall"):
                with self.subTest(engine=engine, time=time_mode):
                    out = os.path.join(self.tmp.name, engine + time_mode)
                    p, controller = self.start(engine=engine, time_mode=time_mode, out=out)
                    time.sleep(1.2)  # past the engine's 0.5 s flushes
                    os.kill(controller, signal.SIGKILL)
                    stdout, stderr = p.communicate(timeout=60)
                    self.assertEqual(p.returncode, 1, stdout + stderr)
                    s = self.assert_files_parse(out)
                    self.assertEqual(s["verdict"]["how"], "controller_killed", s["verdict"])
                    self.assertIn("SIGKILL", s["verdict"]["why"])
                    self.assertGreater(s["engine_time_s"], 0.0)
                    self.assertEqual(s["samples"], s["files"]["trace.csv"]["records"])
                    if engine == "in-process":  # the engine died with it: files whole up to a stated time
                        self.assertFalse(s["files"]["trace.csv"]["complete"])
                        self.assertIn("whole up to t =", s["files"]["trace.csv"]["note"])
                    else:
                        self.assertTrue(s["files"]["trace.csv"]["complete"])

    def test_kill_9_of_hil_run_stops_its_controller_and_the_summary_says_so(self):
        for engine in ("in-process", "served"):
            for time_mode in ("virtual", "wall"):
                with self.subTest(engine=engine, time=time_mode):
                    out = os.path.join(self.tmp.name, "k" + engine + time_mode)
                    p, controller = self.start(engine=engine, time_mode=time_mode, out=out)
                    time.sleep(0.8)
                    p.kill()
                    p.communicate(timeout=30)
                    self.assertTrue(wait_gone(controller), "the controller outlived hil run")
                    deadline = time.monotonic() + 15
                    while time.monotonic() < deadline and summary_of(out)["verdict"]["result"] == "INCOMPLETE":
                        time.sleep(0.05)
                    s = summary_of(out)
                    self.assertEqual(s["verdict"]["result"], "ERROR", s["verdict"])
                    self.assertEqual(s["verdict"]["how"], "runner_killed")
                    self.assertIn("guardian sent SIGINT", s["controller"]["how"])
                    for f in ("trace.csv", "events.jsonl", "bus.pcapng"):
                        self.assertIn(f, s["files"])
                    self.assert_files_parse(out)

    def test_a_full_disk_is_reported_as_what_it_is(self):
        disk = os.path.join(self.tmp.name, "disk")
        os.mkdir(disk)
        if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", disk], capture_output=True).returncode != 0:
            self.skipTest("cannot mount a tmpfs here (needs root)")
        try:
            out = os.path.join(disk, "run")
            r = hil("run", os.path.join(SCENARIOS, "balance_robot.toml"), "--out", out)
            self.assertEqual(r.returncode, 3, r.stdout + r.stderr)
            s = self.assert_files_parse(out)
            self.assertEqual(s["verdict"]["result"], "ERROR")
            self.assertEqual(s["verdict"]["how"], "write_failed")
            self.assertIn("No space left on device (ENOSPC)", s["verdict"]["why"])
            self.assertFalse(all(f["complete"] for f in s["files"].values()))
        finally:
            subprocess.run(["umount", disk])

    @unittest.skipUnless(shutil.which("tshark"), "tshark not installed")
    def test_a_nack_is_visible_in_tshark_and_in_the_events(self):
        r = hil("run", PROBE, "--out", self.out, "--", os.path.join(BIN, "verdict_probe"), "--nack")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)  # the probe saw every 0x50 read fail
        fields = subprocess.run(["tshark", "-r", os.path.join(self.out, "bus.pcapng"), "-Y", "i2c.addr == 0x50", "-T",
                                 "fields", "-e", "frame.len", "-e", "frame.comment"],
                                capture_output=True, text=True, timeout=60).stdout.splitlines()
        self.assertEqual(len(fields), 501, fields[:3])  # once per period, never its read message
        self.assertEqual(fields[0], "1\taddress NACK: nothing acknowledged 0x50 (write); STOP")
        verbose = subprocess.run(["tshark", "-r", os.path.join(self.out, "bus.pcapng"), "-V", "-Y", "frame.number == 3"],
                                 capture_output=True, text=True, timeout=60).stdout
        self.assertIn("Packet comments", verbose)
        self.assertIn("address NACK", verbose)
        with open(os.path.join(self.out, "events.jsonl")) as f:
            nacks = [json.loads(line) for line in f if '"i2c_nack"' in line]
        self.assertEqual(nacks[0]["source"], "i2c-1")
        self.assertIn("address NACK at 0x50", nacks[0]["detail"])
        self.assertEqual(len(nacks), 10 + 4)  # 10, then one per second of the 5 s run
        self.assertIn("so far", nacks[-1]["detail"])
        s = summary_of(self.out)
        self.assertEqual(s["failures"]["i2c-1: address NACK at 0x50"], 501)


class DaqmxErrorsTest(unittest.TestCase):
    def test_daqmx_errors_the_library_returns_are_events_of_the_run(self):
        with tempfile.TemporaryDirectory(prefix="hil-daqerr-") as tmp:
            scenario = os.path.join(tmp, "s.toml")
            with open(scenario, "w") as f:
                f.write(f'extends = "{SCENARIOS}/maglev.toml"\n[run]\nends = "by_itself"\n')
            out = os.path.join(tmp, "run")
            r = hil("run", scenario, "--out", out, "--", os.path.join(BIN, "daqmx_error_probe"))
            self.assertIn("first status -200220", r.stdout, r.stderr)
            with open(os.path.join(out, "events.jsonl")) as f:
                errors = [json.loads(line) for line in f if '"daqmx_error"' in line]
            self.assertEqual(len(errors), 10)  # 15 at one instant: the first 10, then one per second
            self.assertEqual(errors[0]["source"], "bridge")
            self.assertIn("DAQmxCreateAIVoltageChan returned -200220", errors[0]["detail"])
            s = summary_of(out)
            self.assertEqual(s["bridge"]["recorded"]["daqmx_error"], 15)


class ServeRunTest(unittest.TestCase):
    """`hil serve --run-dir`: a run with a verdict for a controller started elsewhere."""

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-serve-run-")
        self.out = os.path.join(self.tmp.name, "run")

    def tearDown(self):
        self.tmp.cleanup()

    def serve(self, endpoint, *extra, scenario=PROBE):
        p = subprocess.Popen([HIL, "--log-level", "warn", "serve", scenario, "--listen", endpoint, "--run-dir", self.out,
                              *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        wait_connectable(endpoint)
        return p

    def client(self, endpoint, *probe_args):
        return subprocess.run([HIL, "exec", "--connect", endpoint, "--", os.path.join(BIN, "verdict_probe"), *probe_args],
                              capture_output=True, text=True, timeout=60)

    def test_a_remote_controller_over_tcp_gets_a_verdict(self):
        endpoint = f"tcp:127.0.0.1:{free_tcp_port()}"
        server = self.serve(endpoint, "--insecure")  # (the token: test_serve_token.py)
        c = self.client(endpoint)
        self.assertEqual(c.returncode, 0, c.stderr)  # stopped by its bridge at the run's 5 s
        out, err = server.communicate(timeout=60)
        self.assertEqual(server.returncode, 0, out + err)
        self.assertIn("hil serve: probe", out)
        self.assertIn("result: PASS", out)
        s = summary_of(self.out)
        self.assertEqual(s["verdict"]["result"], "PASS")
        self.assertEqual(s["clients"], 1)
        self.assertAlmostEqual(s["engine_time_s"], 5.0, delta=0.05)
        self.assertTrue(all(f["complete"] for f in s["files"].values()), s["files"])
        self.assertEqual(s["assertions"][0]["passed"], True)

    def test_a_remote_controller_that_leaves_early_fails_the_run(self):
        endpoint = "unix:" + os.path.join(self.tmp.name, "h.sock")
        server = self.serve(endpoint)
        self.client(endpoint, "--until", "1.0", "--then", "exit:0")
        out, err = server.communicate(timeout=60)
        self.assertEqual(server.returncode, 1, out + err)
        s = summary_of(self.out)
        self.assertEqual(s["verdict"]["how"], "ended_early")
        self.assertIn("the clients left at t = 1.0", s["verdict"]["why"])

    def test_a_remote_controller_that_fails_or_crashes_fails_the_served_run(self):
        for args, how, why in ((("--until", "1.0", "--then", "exit:3"), "controller_failed", "exited with status 3"),
                               (("--until", "1.0", "--then", "segv"), "controller_killed", "was killed by SIGSEGV"),
                               (("--until", "1.0", "--then", "kill"), "controller_killed", "was killed by SIGKILL")):
            with self.subTest(how=how, args=args):
                shutil.rmtree(self.out, ignore_errors=True)
                endpoint = "unix:" + os.path.join(self.tmp.name, "h.sock")
                server = self.serve(endpoint)
                c = self.client(endpoint, *args)
                out, err = server.communicate(timeout=60)
                self.assertEqual(server.returncode, 1, out + err)
                s = summary_of(self.out)
                hows = [x["how"] for x in s["verdict"]["causes"]]
                self.assertIn(how, hows, s["verdict"])
                self.assertIn(why, json.dumps(s["verdict"]))
                self.assertEqual(len(s["client_exits"]), 1)
                # hil exec ends as its program did
                self.assertEqual(c.returncode, 3 if "exit:3" in args else -(11 if "segv" in args else 9))
                with open(os.path.join(self.out, "events.jsonl")) as f:
                    kinds = [json.loads(line)["kind"] for line in f]
                self.assertIn("client_start", kinds)
                self.assertIn("client_exit", kinds)

    def test_a_remote_controller_ignoring_the_stop_did_not_stop(self):
        endpoint = "unix:" + os.path.join(self.tmp.name, "h.sock")
        server = self.serve(endpoint)
        self.client(endpoint, "--until", "0", "--then", "ignore")
        out, err = server.communicate(timeout=60)
        self.assertEqual(server.returncode, 1, out + err)
        self.assertEqual(summary_of(self.out)["verdict"]["how"], "did_not_stop")

    def test_a_virtual_time_run_nobody_comes_to_ends_with_no_client(self):
        endpoint = "unix:" + os.path.join(self.tmp.name, "h.sock")
        server = self.serve(endpoint, "--client-wait-s", "1")
        out, err = server.communicate(timeout=60)
        self.assertEqual(server.returncode, 1, out + err)
        self.assertEqual(summary_of(self.out)["verdict"]["how"], "no_client")
        self.assertIn("no client connected in 1 s", err)

    def test_a_wall_clock_run_ends_at_its_duration(self):
        endpoint = "unix:" + os.path.join(self.tmp.name, "h.sock")
        server = self.serve(endpoint, "--time", "wall", "--duration", "1.0")
        c = self.client(endpoint)  # loops until it is stopped
        out, err = server.communicate(timeout=60)
        self.assertEqual(server.returncode, 0, out + err + c.stdout + c.stderr)
        s = summary_of(self.out)
        self.assertEqual(s["verdict"]["result"], "PASS")
        self.assertGreaterEqual(s["engine_time_s"], 0.95)
        # Its hil exec stopped it at the end with SIGINT, and it shut down cleanly (status 0).
        self.assertEqual(c.returncode, 0, c.stdout + c.stderr)
        self.assertEqual(s["client_exits"][0].get("exit_code"), 0, s["client_exits"])
        self.assertGreaterEqual(s["client_exits"][0]["t_s"], 1.0)

    def test_a_remote_controller_ignoring_the_stop_in_wall_time_did_not_stop(self):
        # Wall time: hil exec sends SIGINT at the run's end, SIGTERM 2 s and SIGKILL 3 s later (as
        # hil run does); a client that ignores both is judged, not cut off by the server's close.
        endpoint = "unix:" + os.path.join(self.tmp.name, "h.sock")
        server = self.serve(endpoint, "--time", "wall", "--duration", "1.0")
        c = self.client(endpoint, "--until", "0", "--then", "ignore")
        out, err = server.communicate(timeout=60)
        self.assertEqual(server.returncode, 1, out + err)
        s = summary_of(self.out)
        self.assertEqual(s["verdict"]["how"], "did_not_stop", s["verdict"])
        self.assertEqual(s["client_exits"][0]["signal"], "SIGKILL")
        self.assertGreater(s["client_exits"][0]["t_s"], 1.0 + 2.9)  # SIGKILL 3 s after the end (engine clock)
        self.assertEqual(c.returncode, -signal.SIGKILL)  # hil exec ends as its program did

    def test_a_second_server_does_not_take_a_live_socket_and_a_file_is_never_deleted(self):
        path = os.path.join(self.tmp.name, "h.sock")
        server = self.serve("unix:" + path)
        r = hil("serve", PROBE, "--listen", "unix:" + path)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("another server is listening there", r.stderr)
        self.client("unix:" + path)  # the first server still serves a run
        server.communicate(timeout=60)
        self.assertEqual(summary_of(self.out)["verdict"]["result"], "PASS")
        not_a_socket = os.path.join(self.tmp.name, "notes.txt")
        with open(not_a_socket, "w") as f:
            f.write("precious")
        r = hil("serve", PROBE, "--listen", "unix:" + not_a_socket)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("exists and is not a socket", r.stderr)
        with open(not_a_socket) as f:
            self.assertEqual(f.read(), "precious")


class ResolvedScenarioTest(unittest.TestCase):
    """The engine of `hil run` builds the run directory's resolved scenario.toml, overrides applied:
    the file says what ran, and running it again replays the run byte for byte."""

    SCENARIO = os.path.join(SRC, "scenarios", "balance_robot.toml")  # virtual time, bus timing on

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-resolved-")

    def tearDown(self):
        self.tmp.cleanup()

    def run_to(self, name, scenario, *extra):
        out = os.path.join(self.tmp.name, name)
        r = hil("run", scenario, "--out", out, *extra)
        self.assertTrue(os.path.exists(os.path.join(out, "summary.json")), r.stdout + r.stderr)
        return out

    def read(self, out, name):
        with open(os.path.join(out, name), "rb") as f:
            return f.read()

    def test_an_override_is_in_scenario_toml_and_the_file_replays_the_run(self):
        default = self.run_to("default", self.SCENARIO)
        off = self.run_to("off", self.SCENARIO, "--bus-timing", "off")
        resolved = self.read(off, "scenario.toml").decode()
        self.assertRegex(resolved, r"(?m)^bus_timing = false$")
        self.assertEqual(summary_of(off)["provenance"]["overrides"], {"time.bus_timing": False})
        # The override reached the engine: transfers no longer take bus time.
        self.assertNotEqual(self.read(default, "bus.pcapng"), self.read(off, "bus.pcapng"))
        replay = self.run_to("replay", os.path.join(off, "scenario.toml"))
        for f in ("trace.csv", "bus.pcapng", "events.jsonl"):
            self.assertEqual(self.read(off, f), self.read(replay, f), f)
        self.assertEqual(summary_of(replay)["verdict"]["result"], summary_of(off)["verdict"]["result"])

    def test_a_time_mode_override_is_what_the_engine_ran_and_what_the_file_says(self):
        out = self.run_to("wall", self.SCENARIO, "--time", "wall")
        self.assertRegex(self.read(out, "scenario.toml").decode(), r"(?m)^mode = 'wall'$")
        self.assertEqual(summary_of(out)["time_mode"], "wall")

    def test_the_controller_given_on_the_command_line_is_the_recorded_command(self):
        out = self.run_to("cmd", self.SCENARIO, "--", "balance_pid", "--controller", "pid")
        m = re.search(r"(?m)^command = \[(.*)\]$", self.read(out, "scenario.toml").decode())
        self.assertIsNotNone(m)
        self.assertEqual(re.findall(r"'([^']*)'", m.group(1)), ["balance_pid", "--controller", "pid"])

    def test_a_bridge_assuming_another_time_mode_is_refused(self):
        # HIL_TIME is the bridge's side; the scenario is the one source of the time mode.
        env = dict(os.environ, LD_PRELOAD=os.path.join(BIN, "..", "lib", "libhil_preload.so"),
                   HIL_SCENARIO=self.SCENARIO, HIL_TIME="wall")
        r = subprocess.run([os.path.join(BIN, "i2c_errno_probe")], env=env, capture_output=True, text=True,
                           timeout=60)
        self.assertIn('says time.mode = "virtual"', r.stderr)

    def test_a_scenario_toml_changed_before_the_engine_starts_is_refused_not_run(self):
        # The engine starts at the controller's first bridge call; a file changed before then
        # (here by the wrapper, deterministically) must not become the rig, least of all a
        # passing one: this scenario fails (45 deg), the edited one would pass.
        hard = os.path.join(self.tmp.name, "hard.toml")
        with open(hard, "w") as f:
            f.write(f'extends = "{self.SCENARIO}"\n[plant.params]\ninitial_tilt_deg = 45.0\n'
                    '[run]\nduration_s = 3.0\n')
        out = os.path.join(self.tmp.name, "tampered")
        edit = (f"sed -i 's/initial_tilt_deg = 45.0/initial_tilt_deg = 3.0/' {out}/scenario.toml; "
                f"exec {os.path.join(BIN, 'balance_pid')}")
        r = hil("run", hard, "--time", "wall", "--out", out, "--", "/bin/sh", "-c", edit)
        self.assertIn("changed after hil run checked and recorded it", r.stderr)
        self.assertNotEqual(summary_of(out)["verdict"]["result"], "PASS", r.stdout)
        self.assertNotEqual(r.returncode, 0)
