# SPDX-License-Identifier: MIT
"""Install and packages (docs/install.md): `cmake --install` into a temporary prefix, moved
elsewhere, runs the rigs with no build tree in sight; an external CMake project and a
pkg-config build embed the installed libraries; the Debian packages install with dpkg, run the
default scenario and remove cleanly."""
import glob
import json
import os
import re
import shutil
import subprocess
import tempfile
import unittest

from hil_harness import BIN, SRC

BUILD = os.path.dirname(os.path.abspath(BIN))
MULTIARCH = subprocess.run(["gcc", "-print-multiarch"], capture_output=True, text=True).stdout.strip()
LIBDIR = os.path.join("lib", MULTIARCH) if MULTIARCH else "lib"
# Nothing of the caller's: no HIL_* variables, no build tree on PATH.
CLEAN_ENV = {"PATH": "/usr/bin:/bin", "HOME": "/tmp", "LANG": "C.UTF-8"}


def project_version():
    with open(os.path.join(SRC, "CMakeLists.txt")) as f:
        return re.search(r"project\(hil_bridge VERSION ([0-9.]+)", f.read()).group(1)


def run(argv, cwd, timeout=300, env=None):
    return subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          env=CLEAN_ENV if env is None else env)


def summary_of(work):
    (path,) = glob.glob(os.path.join(work, "runs", "*", "summary.json"))
    with open(path) as f:
        return json.load(f)


class PrefixInstallTest(unittest.TestCase):
    """One install for the class: `cmake --install --strip`, then the tree moved."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="hil-install-")
        stage = os.path.join(cls.tmp.name, "stage")
        r = subprocess.run(["cmake", "--install", BUILD, "--prefix", stage, "--strip"],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stdout + r.stderr
        # Relocatable: hil finds its files relative to itself, wherever the tree is.
        cls.prefix = os.path.join(cls.tmp.name, "moved")
        os.rename(stage, cls.prefix)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def hil_run(self, scenario, prefix=None):
        prefix = prefix or self.prefix
        work = tempfile.mkdtemp(dir=self.tmp.name, prefix="work-")
        r = run([os.path.join(prefix, "bin", "hil"), "--log-level", "warn", "run", scenario], work)
        return r, work

    def assert_from_prefix(self, summary):
        p = summary["provenance"]
        self.assertTrue(p["preload"].startswith(self.prefix + "/"), p["preload"])
        self.assertTrue(p["controller"]["path"].startswith(self.prefix + "/"), p["controller"])
        for f in p["scenario_files"]:
            self.assertTrue(f["path"].startswith(self.prefix + "/"), f)
        self.assertNotIn(BUILD, json.dumps(summary))

    def test_layout(self):
        expected = ["bin/hil",
                    f"{LIBDIR}/hil-bridge/libhil_preload.so",
                    f"{LIBDIR}/hil-bridge/libnidaqmx.so.1",
                    f"{LIBDIR}/hil-bridge/libnidaqmx.so",
                    "libexec/hil-bridge/balance_pid",
                    "libexec/hil-bridge/double_pendulum_lqr",
                    "libexec/hil-bridge/maglev_posicast",
                    "include/hil-bridge/NIDAQmx.h",
                    "include/hil-bridge/emulator/world.hpp",
                    f"{LIBDIR}/libhil_emulator.a",
                    f"{LIBDIR}/cmake/hil_bridge/hil_bridgeConfig.cmake",
                    f"{LIBDIR}/pkgconfig/hil-bridge.pc",
                    "share/hil-bridge/scenarios/balance_robot.toml",
                    "share/hil-bridge/examples/experiments/robot_delay/campaign.toml",
                    "share/hil-bridge/wireshark/hil_i2c.lua",
                    "share/doc/hil-bridge/copyright",
                    "share/doc/hil-bridge/verdict.md"]
        for rel in expected:
            self.assertTrue(os.path.exists(os.path.join(self.prefix, rel)), rel)
        # The drop-in NI-DAQmx library is never where the dynamic linker looks by default.
        self.assertFalse(glob.glob(os.path.join(self.prefix, LIBDIR, "libnidaqmx*")))
        self.assertFalse(glob.glob(os.path.join(self.prefix, "bin", "balance_pid")))
        with open(os.path.join(self.prefix, "share/doc/hil-bridge/copyright")) as f:
            self.assertIn("MIT License", f.read())

    def test_version(self):
        r = run([os.path.join(self.prefix, "bin", "hil"), "--version"], self.tmp.name)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(r.stdout.startswith(f"hil-bridge {project_version()} (commit "), r.stdout)

    def test_default_scenario_by_name_from_the_prefix(self):
        r, work = self.hil_run("balance_robot")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn("result: PASS", r.stdout)
        s = summary_of(work)
        self.assertEqual(s["verdict"]["result"], "PASS")
        self.assertEqual(s["provenance"]["hil_version"], project_version())
        self.assert_from_prefix(s)

    def test_daqmx_rig_from_the_prefix(self):
        # double_pendulum_lqr links libnidaqmx.so.1: hil points it at the private folder's.
        r, work = self.hil_run(os.path.join(self.prefix, "share/hil-bridge/scenarios/double_pendulum.toml"))
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        s = summary_of(work)
        self.assertEqual(s["verdict"]["result"], "PASS")
        self.assert_from_prefix(s)

    def test_experiment_campaign_plan_finds_its_scenario(self):
        plan = os.path.join(self.prefix, "share/hil-bridge/examples/experiments/robot_regulation/campaign.toml")
        r = run([os.path.join(self.prefix, "bin", "hil"), "campaign", "list", plan], self.tmp.name)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)

    def test_missing_preload_is_an_error_not_a_run(self):
        broken = os.path.join(self.tmp.name, "broken")
        shutil.copytree(self.prefix, broken, symlinks=True)
        os.remove(os.path.join(broken, LIBDIR, "hil-bridge", "libhil_preload.so"))
        work = tempfile.mkdtemp(dir=self.tmp.name, prefix="work-")
        r = run([os.path.join(broken, "bin", "hil"), "run", "balance_robot"], work)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("libhil_preload.so", r.stderr)
        self.assertNotIn("result: PASS", r.stdout)

    def test_unknown_scenario_name_is_reported(self):
        r, _ = self.hil_run("no_such_rig")
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        self.assertIn("no_such_rig", r.stderr)

    def test_cmake_project_embeds_the_installed_world(self):
        build = os.path.join(self.tmp.name, "consumer-cmake")
        env = dict(CLEAN_ENV, CMAKE_PREFIX_PATH=self.prefix)
        for argv in (["cmake", "-S", os.path.join(SRC, "tests/install/consumer"), "-B", build],
                     ["cmake", "--build", build]):
            r = run(argv, self.tmp.name, env=env)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assert_consumer_runs(os.path.join(build, "consumer"))

    def test_pkg_config_build_embeds_the_installed_world(self):
        env = dict(CLEAN_ENV, PKG_CONFIG_PATH=os.path.join(self.prefix, LIBDIR, "pkgconfig"))
        flags = run(["pkg-config", "--cflags", "--libs", "hil-bridge"], self.tmp.name, env=env)
        self.assertEqual(flags.returncode, 0, flags.stderr)
        self.assertIn(self.prefix, flags.stdout)
        exe = os.path.join(self.tmp.name, "consumer-pc")
        r = run(["g++", "-std=c++20", "-o", exe, os.path.join(SRC, "tests/install/consumer/consumer.cpp"),
                 *flags.stdout.split()], self.tmp.name, env=env)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assert_consumer_runs(exe)

    def assert_consumer_runs(self, exe):
        r = run([exe, os.path.join(self.prefix, "share/hil-bridge/scenarios/md25_bench.toml")], self.tmp.name)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        m = re.match(r"encoder1 (-?\d+) revision (\d+)", r.stdout)
        self.assertTrue(m, r.stdout)
        # 1 s at full forward (EMG30: 360 counts/rev, ~170 rpm at 12 V unloaded, ramped by the
        # MD25's acceleration): hundreds of counts, not a few.
        self.assertGreater(int(m.group(1)), 300)
        self.assertEqual(int(m.group(2)), 1)


class DebianPackageTest(unittest.TestCase):
    """cpack -G DEB, dpkg -i, hil run of the default scenario, dpkg -r."""

    PACKAGES = ("hil-bridge", "hil-bridge-dev")

    def setUp(self):
        if os.geteuid() != 0:
            self.skipTest("dpkg -i needs root")
        if shutil.which("dpkg") is None or shutil.which("dpkg-shlibdeps") is None:
            self.skipTest("dpkg / dpkg-shlibdeps (dpkg-dev) not installed")
        for p in self.PACKAGES:
            status = subprocess.run(["dpkg-query", "-W", "-f", "${Status}", p], capture_output=True, text=True)
            if "installed" in status.stdout and "not-installed" not in status.stdout:
                self.skipTest(f"{p} is installed on this machine: the test would replace it")
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-deb-")

    def tearDown(self):
        subprocess.run(["dpkg", "-r", *self.PACKAGES], capture_output=True, text=True)
        self.tmp.cleanup()

    def test_packages_install_run_and_remove(self):
        out = os.path.join(self.tmp.name, "packages")
        r = subprocess.run(["cpack", "-G", "DEB", "--config", os.path.join(BUILD, "CPackConfig.cmake"), "-B", out],
                           capture_output=True, text=True, timeout=600, cwd=BUILD)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        version = project_version()
        debs = [glob.glob(os.path.join(out, f"{p}_{version}_*.deb")) for p in self.PACKAGES]
        self.assertTrue(all(len(d) == 1 for d in debs), debs)
        debs = [d[0] for d in debs]
        info = subprocess.run(["dpkg-deb", "-f", debs[0], "Depends"], capture_output=True, text=True).stdout
        for dependency in ("libc6", "libfmt9", "libspdlog1.10", "libssl3"):
            self.assertIn(dependency, info)
        r = subprocess.run(["dpkg", "-i", *debs], capture_output=True, text=True, timeout=300)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        listed = subprocess.run(["dpkg", "-L", "hil-bridge"], capture_output=True, text=True).stdout.split()
        self.assertIn("/usr/bin/hil", listed)
        self.assertIn("/usr/share/doc/hil-bridge/copyright", listed)
        self.assertIn(f"/usr/{LIBDIR}/hil-bridge/libhil_preload.so", listed)

        work = os.path.join(self.tmp.name, "work")
        os.mkdir(work)
        r = run(["/usr/bin/hil", "--log-level", "warn", "run", "balance_robot"], work)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        s = summary_of(work)
        self.assertEqual(s["verdict"]["result"], "PASS")
        self.assertEqual(s["provenance"]["preload"], f"/usr/{LIBDIR}/hil-bridge/libhil_preload.so")
        self.assertEqual(s["provenance"]["controller"]["path"], "/usr/libexec/hil-bridge/balance_pid")

        build = os.path.join(self.tmp.name, "consumer")
        for argv in (["cmake", "-S", os.path.join(SRC, "tests/install/consumer"), "-B", build],
                     ["cmake", "--build", build]):
            r = run(argv, self.tmp.name)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        r = run([os.path.join(build, "consumer"), "/usr/share/hil-bridge/scenarios/md25_bench.toml"], self.tmp.name)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)

        r = subprocess.run(["dpkg", "-r", *self.PACKAGES], capture_output=True, text=True, timeout=300)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertFalse(os.path.exists("/usr/bin/hil"))
        self.assertFalse(os.path.exists("/usr/share/hil-bridge"))


if __name__ == "__main__":
    unittest.main()
