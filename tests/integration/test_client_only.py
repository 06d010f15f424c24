# SPDX-License-Identifier: MIT
"""The client-only build for a Raspberry Pi (docs/client-only.md): cross-compiled for arm64 with
Debian's crossbuild-essential-arm64, it holds the preload, the drop-in libnidaqmx.so.1 and the
reference controllers, needs nothing but the C and C++ runtimes, and -- run under qemu-user, as
on a Pi -- its controllers reach `hil serve` over TCP with the token and get the server's verdict:
PASS when they control the rig, FAIL when they stop early or were refused."""
import json
import os
import shutil
import signal
import subprocess
import tempfile
import unittest

from hil_harness import BIN, HIL, SRC, free_tcp_port, wait_connectable

BUILD = os.path.abspath(os.path.join(BIN, "..", "client-arm64"))
SYSROOT = "/usr/aarch64-linux-gnu"
QEMU = shutil.which("qemu-aarch64-static") or shutil.which("qemu-aarch64")
CROSS = shutil.which("aarch64-linux-gnu-g++")
ROBOT = os.path.join(SRC, "scenarios", "balance_robot.toml")
PENDULUM = os.path.join(SRC, "scenarios", "double_pendulum.toml")
# What an arm64 program of the build may load: the C library, libm, the C++ runtime, the loader.
RUNTIMES = {"libc.so.6", "libm.so.6", "libstdc++.so.6", "libgcc_s.so.1", "ld-linux-aarch64.so.1",
            "libnidaqmx.so.1"}


def needed(path):
    out = subprocess.run(["readelf", "-d", path], capture_output=True, text=True, check=True).stdout
    return {line.split("[", 1)[1].split("]", 1)[0] for line in out.splitlines() if "(NEEDED)" in line}


@unittest.skipUnless(CROSS and QEMU, "needs crossbuild-essential-arm64 and qemu-user-static (scripts/setup.sh)")
class ClientOnlyArm64Test(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        # Configured once into the build tree, rebuilt incrementally: what a user types.
        subprocess.run(["cmake", "-S", SRC, "-B", BUILD, "-DHIL_CLIENT_ONLY=ON",
                        f"-DCMAKE_TOOLCHAIN_FILE={os.path.join(SRC, 'cmake', 'aarch64-linux-gnu.cmake')}"],
                       check=True, capture_output=True, text=True, timeout=300)
        r = subprocess.run(["cmake", "--build", BUILD, "-j", str(os.cpu_count() or 2)],
                           capture_output=True, text=True, timeout=600)
        if r.returncode != 0:
            raise AssertionError("the arm64 client-only build failed:\n" + r.stdout[-4000:] + r.stderr[-4000:])

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-client-")
        self.run_dir = os.path.join(self.tmp.name, "run")
        self.token = os.path.join(self.tmp.name, "token")
        self.server = None

    def tearDown(self):
        if self.server and self.server.poll() is None:
            self.server.send_signal(signal.SIGTERM)
            self.server.communicate(timeout=30)
        self.tmp.cleanup()

    def serve(self, scenario, *extra):
        self.endpoint = f"tcp:127.0.0.1:{free_tcp_port()}"
        self.server = subprocess.Popen([HIL, "--log-level", "warn", "serve", scenario, "--listen", self.endpoint,
                                        "--run-dir", self.run_dir, "--token-file", self.token, *extra],
                                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        wait_connectable(self.endpoint)

    def on_the_pi(self, program, *args, token=True, connect=True, extra_env=()):
        """The arm64 program as it runs on the Pi: LD_PRELOAD and HIL_CONNECT, no hil."""
        env = ["-E", f"LD_PRELOAD={BUILD}/lib/libhil_preload.so", "-E", f"LD_LIBRARY_PATH={BUILD}/lib"]
        if connect:
            env += ["-E", f"HIL_CONNECT={self.endpoint}"]
        if token:
            env += ["-E", f"HIL_TOKEN_FILE={self.token}"]
        for e in extra_env:
            env += ["-E", e]
        clean = {k: v for k, v in os.environ.items() if not k.startswith("HIL_")}
        return subprocess.run([QEMU, "-L", SYSROOT, *env, os.path.join(BUILD, "bin", program), *args],
                              capture_output=True, text=True, timeout=120, env=clean)

    def verdict(self):
        out, err = self.server.communicate(timeout=60)
        with open(os.path.join(self.run_dir, "summary.json")) as f:
            return self.server.returncode, json.load(f), out + err

    def test_the_build_is_arm64_and_needs_only_the_c_and_cxx_runtimes(self):
        for name in ("lib/libhil_preload.so", "lib/libnidaqmx.so.1", "bin/balance_pid", "bin/double_pendulum_lqr"):
            path = os.path.join(BUILD, name)
            header = subprocess.run(["readelf", "-h", path], capture_output=True, text=True, check=True).stdout
            self.assertRegex(header, r"Machine:\s+AArch64", name)
            self.assertLessEqual(needed(path), RUNTIMES, name)  # no fmt, spdlog, zlib, Boost, engine
        self.assertFalse(os.path.exists(os.path.join(BUILD, "bin", "hil")))

    def test_it_installs_the_private_library_folder_controllers_and_header_only(self):
        prefix = os.path.join(self.tmp.name, "prefix")
        subprocess.run(["cmake", "--install", BUILD, "--prefix", prefix], check=True, capture_output=True, timeout=120)
        files = sorted(os.path.relpath(os.path.join(d, f), prefix) for d, _, fs in os.walk(prefix) for f in fs)
        for want in ("lib/aarch64-linux-gnu/hil-bridge/libhil_preload.so",
                     "lib/aarch64-linux-gnu/hil-bridge/libnidaqmx.so.1", "libexec/hil-bridge/balance_pid",
                     "libexec/hil-bridge/double_pendulum_lqr", "include/hil-bridge/NIDAQmx.h",
                     "share/doc/hil-bridge/copyright"):
            self.assertIn(want, files)
        self.assertFalse([f for f in files if f.startswith("bin/")], files)

    def test_an_arm64_robot_controller_over_tcp_with_the_token_passes(self):
        self.serve(ROBOT)
        c = self.on_the_pi("balance_pid")
        self.assertEqual(c.returncode, 0, c.stderr)  # stopped by its bridge at the run's virtual end
        rc, s, log = self.verdict()
        self.assertEqual(rc, 0, log)
        self.assertEqual(s["verdict"]["result"], "PASS", s["verdict"])
        self.assertEqual(s["clients"], 1)
        self.assertAlmostEqual(s["engine_time_s"], 10.0, delta=0.05)
        self.assertTrue(all(a["passed"] for a in s["assertions"]), s["assertions"])

    def test_an_arm64_daqmx_controller_passes_and_one_that_stops_early_fails(self):
        self.serve(PENDULUM)
        c = self.on_the_pi("double_pendulum_lqr", "--duration", "20")
        self.assertEqual(c.returncode, 0, c.stderr)
        rc, s, log = self.verdict()
        self.assertEqual((rc, s["verdict"]["result"]), (0, "PASS"), log)
        self.assertEqual(len(s["assertions"]), 4)
        # The same controller leaving at 5 s of the 20 s run: the server's verdict says so.
        shutil.rmtree(self.run_dir)
        self.serve(PENDULUM)
        c = self.on_the_pi("double_pendulum_lqr", "--duration", "5")
        self.assertEqual(c.returncode, 0, c.stderr)
        rc, s, log = self.verdict()
        self.assertEqual(rc, 1, log)
        self.assertEqual(s["verdict"]["how"], "ended_early", s["verdict"])
        self.assertIn("result: FAIL", log)

    def test_without_the_token_the_controller_is_refused_and_the_run_fails(self):
        self.serve(ROBOT, "--client-wait-s", "2")
        c = self.on_the_pi("balance_pid", token=False)
        self.assertNotEqual(c.returncode, 0)
        self.assertIn("refused: this emulator needs its token and got no token", c.stderr)
        self.assertIn("HIL_TOKEN_FILE", c.stderr)
        self.assertNotIn("is `hil serve` running?", c.stderr)  # it is, and it said why it refused
        rc, s, log = self.verdict()
        self.assertEqual(rc, 1, log)
        self.assertEqual(s["verdict"]["how"], "no_client", s["verdict"])
        self.assertIn("refused: no token", log)

    def test_without_hil_connect_the_preload_says_it_has_no_engine(self):
        self.endpoint = "unused"
        c = self.on_the_pi("balance_pid", token=False, connect=False, extra_env=(f"HIL_SCENARIO={ROBOT}",))
        self.assertNotEqual(c.returncode, 0)
        self.assertIn("this is a client-only build of the preload (HIL_CLIENT_ONLY)", c.stderr)
        self.assertIn("set HIL_CONNECT", c.stderr)


if __name__ == "__main__":
    unittest.main()
