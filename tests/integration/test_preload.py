# SPDX-License-Identifier: MIT
"""The preload answers what the kernel answers (issue #19): every bad user pointer is EFAULT,
the file semantics of a character device, closes it cannot see; and the run's end racing
threads that use the bus never hangs (the lock order of bridge/preload/preload.cpp)."""
import json
import os
import subprocess
import tempfile
import unittest

from hil_harness import BIN, SRC, Emulator

BENCH = os.path.join(SRC, "scenarios", "md25_bench.toml")
PRELOAD = os.path.join(BIN, "..", "lib", "libhil_preload.so")


class PreloadSemanticsTest(unittest.TestCase):
    def test_the_preload_needs_no_cpp_shared_library_and_exports_none_of_its_own(self):
        # A C controller then loads no libstdc++.so, libfmt.so or libtomlplusplus.so at its start
        # (docs/campaigns.md "Performance"); the copies built in stay hidden, so a C++ controller
        # keeps its own (threads_cpp_probe, a C++ program, runs under it in test_threads.py).
        d = subprocess.run(["readelf", "-d", PRELOAD], capture_output=True, text=True, check=True).stdout
        needed = {line.split("[")[1].split("]")[0] for line in d.splitlines() if "(NEEDED)" in line}
        self.assertEqual(needed - {"libc.so.6", "libm.so.6", "libz.so.1", "ld-linux-x86-64.so.2"}, set(),
                         needed)
        # C symbols only: no C++ symbol at all (not even a std:: template instance of its own
        # code, or make_shared's unique tag), which a C++ controller would otherwise bind to.
        syms = subprocess.run(["nm", "-D", "--defined-only", PRELOAD], capture_output=True, text=True,
                              check=True).stdout
        exported = [s.split()[-1] for s in syms.splitlines() if s.split()]
        self.assertEqual([s for s in exported if s.startswith("_Z")], [])
        for name in ("open", "ioctl", "read", "write", "close", "clock_gettime", "nanosleep",
                     "hil_bridge_runtime_v1"):
            self.assertIn(name, exported)

    def test_every_case_answers_as_the_kernel_does(self):
        # A real /dev/i2c-9 (a file standing for one; root only) must stay invisible: the rig
        # declares bus 1 alone.
        fake = "/dev/i2c-9"
        made = False
        if not os.path.exists(fake):
            try:
                with open(fake, "w") as f:
                    f.write("a real bus the controller must not reach\n")
                made = True
            except OSError:
                pass
        alias = "/dev/hil-probe-imu"  # a udev-style alias of the emulated bus
        try:
            os.symlink("i2c-1", alias)
            aliased = True
        except OSError:
            aliased = False
        try:
            with Emulator(BENCH) as emu:
                r = emu.run([os.path.join(BIN, "preload_probe")])
        finally:
            if made:
                os.unlink(fake)
            if aliased:
                os.unlink(alias)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn(f"{58 + aliased} check(s), 0 failure(s)", r.stdout)
        for name in ("open_double_leading_slash", "open_symlink_outside_dev", "stat_symlink_outside_dev",
                     "lstat_symlink_is_the_link", "open_symlink_nofollow", "fopen_symlink_outside_dev"):
            self.assertIn("ok " + name, r.stdout)
        self.assertIn("ok reuse_after_exec", r.stdout)
        if aliased:
            self.assertIn("ok open_alias_in_dev", r.stdout)
        self.assertIn("/dev/i2c-9 is not a bus of the rig (ENOENT); the rig declares /dev/i2c-1", r.stderr)
        self.assertGreaterEqual(r.stdout.count("ok I2C_"), 14)  # the EFAULT cases of the ioctls


class ExitRaceTest(unittest.TestCase):
    RUNS = int(os.environ.get("HIL_EXIT_RACE_RUNS", "200"))

    def test_the_end_of_an_in_process_run_racing_bus_calls_never_hangs(self):
        hung, lost = 0, 0
        with tempfile.TemporaryDirectory(prefix="hil-exit-race-") as tmp:
            for i in range(self.RUNS):
                run_dir = os.path.join(tmp, str(i))
                os.mkdir(run_dir)
                env = dict(os.environ, LD_PRELOAD=os.path.realpath(PRELOAD), HIL_SCENARIO=BENCH, HIL_RUN_DIR=run_dir,
                           HIL_TIME="wall")
                try:
                    subprocess.run([os.path.join(BIN, "exit_race_probe")], env=env, capture_output=True, timeout=20)
                except subprocess.TimeoutExpired:
                    hung += 1
                    continue
                path = os.path.join(run_dir, "engine.json")
                if not os.path.exists(path):
                    lost += 1
                    continue
                with open(path) as f:
                    json.load(f)
        self.assertEqual((hung, lost), (0, 0), f"{hung} hung and {lost} lost their results in {self.RUNS} runs")


if __name__ == "__main__":
    unittest.main()
