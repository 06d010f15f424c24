# SPDX-License-Identifier: MIT
"""The seccomp bridge (docs/seccomp.md): controllers LD_PRELOAD cannot reach — linked statically
with glibc or musl, or making raw system calls — run unchanged under hil run and hil exec and
hold the robot; the i2c-dev errno probe answers the same through both bridges; the file's
semantics (fstat, dup, fcntl, poll, bad pointers, threads, children, signals) hold; virtual time
and a lost engine are refused or reported, never passed."""
import fcntl
import hashlib
import json
import os
import re
import subprocess
import tempfile
import time
import unittest

from hil_harness import BENCH, BIN, HIL, SRC, Emulator, wait_connectable
from test_verdict import wait_gone
from test_virtual_time import digests

ROBOT = os.path.join(SRC, "scenarios", "balance_robot.toml")
PROBE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "scenarios", "probe.toml")
ONE_SHOT = ["--set", 'run.ends="by_itself"']


def lines(text, pattern=r"^(ok|FAIL) "):
    return [line for line in text.splitlines() if re.match(pattern, line)]


class SeccompRunTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-seccomp-")

    def tearDown(self):
        self.tmp.cleanup()

    def hil_run(self, scenario, program, *extra, name="run", timeout=120):
        out = os.path.join(self.tmp.name, name)
        r = subprocess.run([HIL, "--log-level", "warn", "run", scenario, "--out", out, *extra, "--",
                            *([os.path.join(BIN, program)] if isinstance(program, str) else
                              [os.path.join(BIN, program[0]), *program[1:]])],
                           capture_output=True, text=True, timeout=timeout)
        summary = None
        if os.path.exists(os.path.join(out, "summary.json")):
            with open(os.path.join(out, "summary.json")) as f:
                summary = json.load(f)
        return r, summary

    def assert_seccomp_pass(self, r, s):
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertEqual(s["verdict"]["result"], "PASS", s["verdict"])
        self.assertEqual(s["bridge"]["kind"], "seccomp")
        self.assertEqual(s["provenance"]["bridge"], "seccomp")
        self.assertIsNone(s["provenance"]["preload"])
        self.assertTrue(s["bridge"]["killable_wait"])  # Linux >= 5.19 on CI
        self.assertGreaterEqual(s["bridge"]["opens"], 1)
        self.assertNotIn("bridge_error", s["bridge"])

    # --- the robot, unchanged controllers the preload cannot reach ------------------------------

    def test_static_glibc_and_musl_controllers_hold_the_robot(self):
        for program in ("balance_pid_static", "balance_pid_musl"):
            with self.subTest(program=program):
                r, s = self.hil_run(ROBOT, program, "--time", "wall", "--set", "run.duration_s=3",
                                    name=program)
                self.assert_seccomp_pass(r, s)
                # 50 Hz for 3 s, about ten transfers a period: every one served through the filter.
                self.assertGreater(s["bridge"]["ioctls"], 2 * 140)  # 50 Hz for 3 s: >= 2 a period
                self.assertTrue(all(a["passed"] for a in s["assertions"]), s["assertions"])

    def test_a_raw_syscall_controller_needs_the_seccomp_bridge(self):
        r, s = self.hil_run(ROBOT, "balance_pid_raw", "--time", "wall", "--set", "run.duration_s=3",
                            "--bridge", "seccomp", name="raw")
        self.assert_seccomp_pass(r, s)
        # Through the preload its system calls reach the real machine: no /dev/i2c-1, a failed
        # run — never a PASS.
        r, s = self.hil_run(ROBOT, "balance_pid_raw", "--time", "wall", "--set", "run.duration_s=3",
                            name="raw-preload")
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        self.assertEqual(s["verdict"]["result"], "FAIL")
        self.assertIn("open /dev/i2c-1", r.stderr)

    # --- the device's semantics -------------------------------------------------------------------

    def test_errno_probe_answers_the_same_through_both_bridges(self):
        r1, s1 = self.hil_run(BENCH, "i2c_errno_probe", *ONE_SHOT, name="preload")
        r2, s2 = self.hil_run(BENCH, "i2c_errno_probe_static", *ONE_SHOT, name="seccomp")
        self.assertEqual(s1["provenance"]["bridge"], "preload")
        self.assert_seccomp_pass(r2, s2)
        self.assertGreaterEqual(len(lines(r1.stdout)), 30, r1.stdout)
        self.assertEqual(lines(r1.stdout), lines(r2.stdout))
        self.assertEqual(lines(r2.stdout, "^FAIL"), [], r2.stdout)

    def test_file_semantics_in_every_build(self):
        for program, extra in (("seccomp_probe_static", []), ("seccomp_probe_musl", []),
                               ("seccomp_probe_raw", ["--bridge", "seccomp"])):
            with self.subTest(program=program):
                r, s = self.hil_run(BENCH, program, *ONE_SHOT, *extra, name=program)
                self.assertEqual(lines(r.stdout, "^FAIL"), [], r.stdout)
                for check in ("fstat: character device 89:1", "I2C_RDWR with a bad pointer: EFAULT",
                              "dup: same file, same slave address", "fcntl F_DUPFD_CLOEXEC",
                              "dup2 to fd 50: ioctl still served", "poll: ready for reading and writing",
                              "a bus the rig does not have: ENOENT", "3 threads x 200 transfers",
                              "a forked child's transfers", "an exec'd child's transfers",
                              "another spelling of /dev/i2c-1 is the device",
                              'openat(fd of /dev, "i2c-1") is the device',
                              "i2c-1 relative to the cwd /dev is the device",
                              "/dev/i2c-1/ (a trailing slash): ENOTDIR",
                              "/dev/./i2c-7, a bus the rig does not have: ENOENT",
                              "writev + readv: one write/read per iovec", "pread: ESPIPE", "lseek: ESPIPE",
                              "write on a dup2 below 1000 fails (EBADF)",
                              "a /proc/self/fd reopen cannot write in silence",
                              "1000 transfers under SIGALRM every 200 us (SA_RESTART)",
                              "1000 transfers under SIGALRM every 200 us (no SA_RESTART)"):
                    self.assertIn("ok " + check, r.stdout)
                self.assert_seccomp_pass(r, s)
                self.assertGreater(s["bridge"]["dups"], 0)
                self.assertGreater(s["bridge"]["stats"], 0)
                self.assertEqual(s["bridge"]["missing_bus"], 2)  # /dev/i2c-7 and /dev/./i2c-7

    # --- how runs end -----------------------------------------------------------------------------

    def test_the_end_of_the_run_and_a_killed_controller(self):
        wall = ["--time", "wall", "--set", "run.duration_s=1.5"]
        r, s = self.hil_run(PROBE, ["verdict_probe_static", "--then", "run"], *wall, name="end")
        self.assert_seccomp_pass(r, s)
        r, s = self.hil_run(PROBE, ["verdict_probe_static", "--until", "0.5", "--then", "kill"], *wall,
                            name="killed")
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        self.assertEqual(s["verdict"]["result"], "FAIL")
        self.assertIn("SIGKILL", json.dumps(s["verdict"]))
        r, s = self.hil_run(PROBE, ["verdict_probe_static", "--until", "0.3", "--then", "spawn"], *wall,
                            name="spawn")
        m = re.search(r"spawned (\d+)", r.stdout + r.stderr)
        self.assertTrue(m, r.stdout + r.stderr)
        self.assert_seccomp_pass(r, s)
        self.assertIn("left_behind", s["controller"])
        self.assertTrue(wait_gone(int(m.group(1)), 5.0), "a process it left behind outlived the run")

    def test_the_bridges_folder_is_removed_and_one_a_killed_hil_left_goes_next_time(self):
        tmp = os.path.join(self.tmp.name, "tmp")
        os.mkdir(tmp)
        env = {**os.environ, "TMPDIR": tmp}
        old = time.time() - 7200

        def folder(name, age=None, content=False):
            path = os.path.join(tmp, name)
            os.mkdir(path)
            if content:
                open(os.path.join(path, "x"), "w").close()
            if age is not None:
                os.utime(path, (age, age))
            return path

        stale = folder("hil-seccomp-files-stale1", old)
        young = folder("hil-seccomp-files-young1")  # its supervisor may not have locked it yet
        held = folder("hil-seccomp-files-held01", old)
        full = folder("hil-seccomp-files-full01", old, content=True)
        other = folder("hil-seccomp-abcdefgh", old)  # not the bridge's (a tempfile name)
        lock = os.open(held, os.O_RDONLY | os.O_DIRECTORY)
        fcntl.flock(lock, fcntl.LOCK_EX)  # a supervisor that lives
        try:
            def run(*extra):
                return subprocess.Popen(
                    [HIL, "--log-level", "warn", "run", PROBE, "--out",
                     os.path.join(self.tmp.name, "run%d" % len(os.listdir(self.tmp.name))),
                     "--time", "wall", *extra, "--", os.path.join(BIN, "verdict_probe_static"),
                     "--then", "run"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                    text=True)

            p = run("--set", "run.duration_s=1.5")
            out, err = p.communicate(timeout=120)
            self.assertEqual(p.returncode, 0, out + err)
            self.assertEqual(sorted(os.listdir(tmp)), sorted(os.path.basename(x) for x in
                                                             (young, held, full, other)))
            # kill -9 of hil mid-run leaves its folder; the next run removes it once it is old.
            p = run("--set", "run.duration_s=60")
            self.addCleanup(p.kill)  # (a no-op once it has been killed and reaped below)
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                left = [n for n in os.listdir(tmp) if n.startswith("hil-seccomp-files-")
                        and os.path.join(tmp, n) not in (young, held, full)]
                if left:
                    break
                time.sleep(0.02)
            self.assertEqual(len(left), 1, os.listdir(tmp))
            # A live hil's folder is locked: old as it may look, another run leaves it alone.
            os.utime(os.path.join(tmp, left[0]), (old, old))
            q = run("--set", "run.duration_s=1.5")
            out, err = q.communicate(timeout=120)
            self.assertEqual(q.returncode, 0, out + err)
            self.assertTrue(os.path.isdir(os.path.join(tmp, left[0])), os.listdir(tmp))
            self.assertIsNone(p.poll())
            p.kill()
            p.communicate(timeout=60)  # hil is gone: nothing of it can remove the folder now
            self.assertTrue(os.path.isdir(os.path.join(tmp, left[0])))
            os.utime(os.path.join(tmp, left[0]), (old, old))
            p = run("--set", "run.duration_s=1.5")
            out, err = p.communicate(timeout=120)
            self.assertEqual(p.returncode, 0, out + err)
            self.assertFalse(os.path.exists(os.path.join(tmp, left[0])), os.listdir(tmp))
            self.assertEqual(sorted(os.listdir(tmp)), sorted(os.path.basename(x) for x in
                                                             (young, held, full, other)))
        finally:
            os.close(lock)

    def test_a_folder_removed_mid_run_fails_the_run_and_says_why(self):
        tmp = os.path.join(self.tmp.name, "gone")
        os.mkdir(tmp)
        p = subprocess.Popen(
            [HIL, "--log-level", "warn", "run", PROBE, "--out", os.path.join(self.tmp.name, "g"),
             "--time", "wall", "--set", "run.duration_s=3", "--",
             os.path.join(BIN, "verdict_probe_static"), "--until", "1.5", "--then", "child"],
            env={**os.environ, "TMPDIR": tmp}, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True)
        self.addCleanup(p.kill)
        deadline = time.monotonic() + 30
        while not os.listdir(tmp) and time.monotonic() < deadline:
            time.sleep(0.01)
        (folder,) = os.listdir(tmp)
        os.rmdir(os.path.join(tmp, folder))  # before the child opens the device again at 1.5 s
        out, err = p.communicate(timeout=120)
        self.assertNotEqual(p.returncode, 0, out + err)
        self.assertNotIn("result: PASS", out + err)
        with open(os.path.join(self.tmp.name, "g", "summary.json")) as f:
            s = json.load(f)
        self.assertNotEqual(s["verdict"]["result"], "PASS")
        self.assertIn("was removed while the run went on", json.dumps(s))

    def test_a_tmpdir_with_a_symlink_double_or_trailing_slash_serves_the_device(self):
        real = os.path.join(self.tmp.name, "real")
        os.mkdir(real)
        link = os.path.join(self.tmp.name, "link")
        os.symlink(real, link)
        for tmpdir in (real + "/", self.tmp.name + "//real", link):
            with self.subTest(tmpdir=tmpdir):
                r = subprocess.run(
                    [HIL, "--log-level", "warn", "run", PROBE, "--out",
                     os.path.join(self.tmp.name, "t%d" % len(os.listdir(self.tmp.name))),
                     "--time", "wall", "--set", "run.duration_s=1.5", "--",
                     os.path.join(BIN, "verdict_probe_static"), "--then", "run"],
                    env={**os.environ, "TMPDIR": tmpdir}, capture_output=True, text=True,
                    timeout=120)
                self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
                self.assertIn("result: PASS", r.stdout + r.stderr)
                self.assertEqual(os.listdir(real), [])

    # --- virtual time (docs/seccomp.md "Virtual time") --------------------------------------------

    def test_virtual_time_runs_are_byte_identical_and_the_same_as_through_the_preload(self):
        runs = {}
        for name, program, extra in (("static-a", "balance_pid_static", ()),
                                     ("static-b", "balance_pid_static", ()),
                                     ("musl", "balance_pid_musl", ()),
                                     ("raw", "balance_pid_raw", ("--bridge", "seccomp")),
                                     ("preload", "balance_pid", ())):
            r, s = self.hil_run(ROBOT, program, *extra, name=name)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            self.assertEqual(s["verdict"]["result"], "PASS", s["verdict"])
            self.assertAlmostEqual(s["engine_time_s"], 10.0, delta=1e-6)
            self.assertIn("stopped by the bridge at the end of the run (SIGINT at 10 s of virtual time)",
                          s["controller"]["how"])
            if name != "preload":
                self.assert_seccomp_pass(r, s)
                b = s["bridge"]
                self.assertTrue(b["virtual_time"])
                self.assertEqual(b["stop_signals"], [{"signal": "SIGINT", "number": 2, "t_s": 10.0}])
                self.assertGreater(b["sleeps"], 400)  # 50 Hz for 10 s, every one of them served
                self.assertNotIn("refused", b)
            digest = digests(os.path.join(self.tmp.name, name))
            with open(os.path.join(self.tmp.name, name, "run.mcap"), "rb") as f:
                digest["run.mcap"] = hashlib.sha256(f.read()).hexdigest()
            runs[name] = digest
        for name in ("static-b", "musl", "raw", "preload"):
            self.assertEqual(runs[name], runs["static-a"], f"{name} differs from the first static run")

    def test_virtual_time_stops_a_static_program_at_the_run_end_and_judges_one_that_ignores_it(self):
        r, s = self.hil_run(PROBE, ["verdict_probe_static", "--then", "run"], name="stops")
        self.assert_seccomp_pass(r, s)
        self.assertEqual([x["signal"] for x in s["bridge"]["stop_signals"]], ["SIGINT"])
        # SIGINT and SIGTERM ignored: its sleeps go on to the SIGKILL at 5 + 3 s of virtual time.
        r, s = self.hil_run(PROBE, ["verdict_probe_static", "--until", "0", "--then", "ignore"], name="ignores")
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        self.assertEqual(s["verdict"]["how"], "did_not_stop", s["verdict"])
        self.assertEqual([(x["signal"], x["t_s"]) for x in s["bridge"]["stop_signals"]],
                         [("SIGINT", 5.0), ("SIGTERM", 7.0), ("SIGKILL", 8.0)])

    def test_virtual_time_serves_every_clock_a_static_program_reads_to_the_nanosecond(self):
        probe = ["seccomp_vtime_probe_static", "--cost-ns", "2000"]  # probe.toml: 2 us per call
        r, s = self.hil_run(PROBE, probe, name="clocks")
        self.assert_seccomp_pass(r, s)
        self.assertEqual(lines(r.stdout, "^not ok"), [], r.stdout)
        self.assertIn("0 failure(s)", r.stdout)
        for name in ("no vDSO", "nanosleep(1 ms)", "futex wait, 1 ms timeout", "select(1, no sets, 1 ms)",
                     "ntp_gettime", "times()", "sysinfo", "clock_nanosleep on clock 99"):
            self.assertIn("ok " + name, r.stdout)
        self.assertEqual(s["bridge"]["notes"], ["virtual time: the program reads a CPU-time clock, which stays "
                                                "real: what it does with it depends on this host"])
        # Changing the clock (even to what it is) is answered EPERM and makes the run INVALID.
        r, s = self.hil_run(PROBE, probe + ["--then", "adjust"], name="adjust")
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        self.assertIn("adjtimex(ADJ_STATUS): -1 Operation not permitted", r.stdout)
        self.assertIn("adjusts the clock (adjtimex)", s["bridge"]["refused"])
        self.assertEqual(s["verdict"]["result"], "INVALID")

    def test_virtual_time_a_program_that_waits_for_its_stop_signal_gets_it_at_the_run_end(self):
        for how in ("pause", "sigsuspend"):
            with self.subTest(how=how):
                r, s = self.hil_run(PROBE, ["seccomp_vtime_probe_static", "--cost-ns", "2000", "--then", how],
                                    name=how)
                self.assert_seccomp_pass(r, s)
                self.assertEqual([(x["signal"], x["t_s"]) for x in s["bridge"]["stop_signals"]], [("SIGINT", 5.0)])
                self.assertIn("stopped at ", r.stdout)  # (it returned from its wait, and exited 0)

    def test_a_refusal_under_hil_exec_makes_the_served_run_invalid(self):
        out = os.path.join(self.tmp.name, "served")
        sock = os.path.join(self.tmp.name, "s.sock")
        server = subprocess.Popen([HIL, "--log-level", "warn", "serve", PROBE, "--listen", "unix:" + sock,
                                   "--run-dir", out], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            wait_connectable("unix:" + sock)
            c = subprocess.run([HIL, "exec", "--connect", "unix:" + sock, "--",
                                os.path.join(BIN, "seccomp_vtime_probe_static"), "--cost-ns", "2000", "--then",
                                "adjust"], capture_output=True, text=True, timeout=120)
            self.assertEqual(c.returncode, 3, c.stdout + c.stderr)
            self.assertIn("hil exec: the seccomp bridge refused: ", c.stderr)
            stdout, stderr = server.communicate(timeout=60)
        finally:
            if server.poll() is None:
                server.kill()
        self.assertEqual(server.returncode, 2, stdout + stderr)
        with open(os.path.join(out, "summary.json")) as f:
            verdict = json.load(f)["verdict"]
        self.assertEqual((verdict["result"], verdict["how"]), ("INVALID", "refused"), verdict)
        self.assertIn("adjusts the clock (adjtimex)", verdict["why"])

    def test_virtual_time_refuses_what_one_clock_cannot_serve(self):
        # A thread or a process, an exec (its new image would read the vDSO), a timer: INVALID,
        # never a verdict on a clock that was not the run's.
        for args, what in ((["verdict_probe_static", "--until", "0.3", "--then", "spawn"], "starts a thread or a process"),
                           (["verdict_probe_static", "--until", "0.3", "--then", "exec"], "execs a new program"),
                           (["seccomp_probe_static"], "")):
            with self.subTest(args=args):
                r, s = self.hil_run(PROBE, args, *ONE_SHOT, name="refused-" + args[-1])
                self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
                self.assertEqual(s["verdict"]["result"], "INVALID", s["verdict"])
                self.assertIn(what, s["bridge"]["refused"])
                self.assertIn("--time wall", s["bridge"]["refused"])
                self.assertIn("refused", json.dumps(s["verdict"]))


class SeccompExecTest(unittest.TestCase):
    def test_hil_exec_serves_a_static_program(self):
        with Emulator() as emu:
            r = emu.run([os.path.join(BIN, "seccomp_probe_static")], timeout=120)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            self.assertEqual(lines(r.stdout, "^FAIL"), [], r.stdout)
            self.assertIn("ok I2C_RDWR: MD25 software revision 1", r.stdout)

    def test_hil_exec_serves_a_static_program_against_virtual_time(self):
        with Emulator(extra=["--time", "virtual"]) as emu:
            r = emu.run([os.path.join(BIN, "i2c_errno_probe_static")], timeout=120)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            self.assertIn("0 failure(s)", r.stdout)
            # What one clock cannot serve (this probe's threads and timers) fails hil exec (3).
            r = emu.run([os.path.join(BIN, "seccomp_probe_static")], timeout=120)
            self.assertEqual(r.returncode, 3, r.stdout + r.stderr)
            self.assertIn("virtual time does not serve", r.stderr)

    def test_an_engine_lost_mid_run_is_not_a_success(self):
        # The program reads the MD25 once, then the engine is killed, then the program exits 0:
        # hil exec must not pass that 0 on as if the rig had been served.
        emu = Emulator()
        emu.start()
        try:
            p = subprocess.Popen(emu.command(["sh", "-c", "i2cget -y 1 0x58 13; read x; exit 0"]),
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            self.assertEqual(p.stdout.readline().strip(), "0x01")
            emu.proc.kill()
            emu.proc.wait(timeout=30)
            out, err = p.communicate("\n", timeout=60)
        finally:
            emu.stop()
            emu.tmp.cleanup()
        self.assertEqual(p.returncode, 3, out + err)
        self.assertIn("was lost while sh ran: its exit status 0 does not say the rig was served", err)

    def test_an_unreachable_engine_fails_the_program_and_says_so(self):
        with tempfile.TemporaryDirectory() as d:
            r = subprocess.run([HIL, "exec", "--connect", "unix:" + os.path.join(d, "none.sock"), "--",
                                os.path.join(BIN, "seccomp_probe_static")],
                               capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 3, r.stdout + r.stderr)
        self.assertIn("the seccomp bridge failed: cannot reach the engine", r.stderr)
        self.assertIn("FAIL open /dev/i2c-1", r.stdout)


class SeccompFilterBenchTest(unittest.TestCase):
    """bench/seccomp_filter_bench.cpp installs the bridge's own two filters (the kernel takes them)
    and measures what they cost the calls they let through; here only that it runs and reports
    every variant (no timing is asserted)."""

    def test_the_filter_bench_installs_both_of_the_bridges_filters(self):
        r = subprocess.run([os.path.join(BIN, "seccomp_filter_bench"), "1"],
                           capture_output=True, text=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        rows = {m.group(1).strip(): int(m.group(2)) for m in
                re.finditer(r"^  (\S.*?)\s+(\d+) insns  getpid \d+\.\d+ .*pipe write\+read \d+\.\d+ ",
                            r.stdout, re.M)}
        self.assertEqual(sorted(rows), sorted(["control", "allow-all", "fd test", "hil (wall)",
                                               "hil (virtual)"]), r.stdout)
        self.assertEqual(rows["control"], 0)
        self.assertGreater(rows["hil (virtual)"], rows["hil (wall)"])
        self.assertGreater(rows["hil (wall)"], rows["fd test"])
        bad = subprocess.run([os.path.join(BIN, "seccomp_filter_bench"), "0"], capture_output=True,
                             text=True, timeout=30)
        self.assertEqual(bad.returncode, 2)
        self.assertIn("usage", bad.stderr)


if __name__ == "__main__":
    unittest.main()
