# SPDX-License-Identifier: MIT
"""The seccomp bridge (docs/seccomp.md): controllers LD_PRELOAD cannot reach — linked statically
with glibc or musl, or making raw system calls — run unchanged under hil run and hil exec and
hold the robot; the i2c-dev errno probe answers the same through both bridges; the file's
semantics (fstat, dup, fcntl, poll, bad pointers, threads, children, signals) hold; virtual time
and a lost engine are refused or reported, never passed."""
import json
import os
import re
import subprocess
import tempfile
import unittest

from hil_harness import BENCH, BIN, HIL, SRC, Emulator
from test_verdict import wait_gone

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

    def test_virtual_time_is_refused_with_the_reason(self):
        r, s = self.hil_run(ROBOT, "balance_pid_static", name="virtual")
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        self.assertIn("statically linked", r.stderr)
        self.assertIn("wall-clock time only", r.stderr)
        self.assertIn("--time wall", r.stderr)
        self.assertIsNone(s)
        r, _ = self.hil_run(ROBOT, "balance_pid_raw", "--bridge", "seccomp", name="virtual-raw")
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        self.assertIn("--bridge seccomp", r.stderr)


class SeccompExecTest(unittest.TestCase):
    def test_hil_exec_serves_a_static_program(self):
        with Emulator() as emu:
            r = emu.run([os.path.join(BIN, "seccomp_probe_static")], timeout=120)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            self.assertEqual(lines(r.stdout, "^FAIL"), [], r.stdout)
            self.assertIn("ok I2C_RDWR: MD25 software revision 1", r.stdout)

    def test_hil_exec_refuses_a_static_program_against_virtual_time(self):
        with Emulator(extra=["--time", "virtual"]) as emu:
            r = emu.run([os.path.join(BIN, "seccomp_probe_static")])
            self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
            self.assertIn("wall-clock time only", r.stderr)
            self.assertNotIn("ok ", r.stdout)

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


if __name__ == "__main__":
    unittest.main()
