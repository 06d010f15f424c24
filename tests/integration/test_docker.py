# SPDX-License-Identifier: MIT
"""The Docker image without a Docker daemon (docs/docker.md): docker/Dockerfile lints clean with
dockerfile-utils (npm, web/package.json), and a broken one does not; the runtime stage's files,
laid out by the same docker/stage-runtime.sh into a directory, run the default rig through the
entrypoint with only what the runtime stage installs; every shared library they need comes from
a package the runtime stage installs or debian:12-slim has; docker/compose.yaml's two commands,
run over loopback with the controller started first, give a passing served run."""
import glob
import json
import os
import re
import shutil
import subprocess
import tempfile
import unittest

import yaml

from hil_harness import BIN, SRC, free_tcp_port

BUILD = os.path.dirname(os.path.abspath(BIN))
LINT = os.path.join(BUILD, "web", "node_modules", ".bin", "dockerfile-utils")
DOCKERFILE = os.path.join(SRC, "docker", "Dockerfile")
# What debian:12-slim has (its Essential and required packages that hil's binaries link).
SLIM_HAS = {"libc6", "libgcc-s1", "libstdc++6", "zlib1g"}


def runtime_packages():
    """The packages the runtime stage's apt-get install line names."""
    with open(DOCKERFILE) as f:
        text = f.read()
    runtime = text[text.index("AS runtime"):]
    m = re.search(r"apt-get install -y --no-install-recommends ([^\n\\&]+)", runtime)
    return set(m.group(1).split())


class DockerfileTest(unittest.TestCase):
    def lint(self, path):
        return subprocess.run([LINT, "lint", path], capture_output=True, text=True, timeout=60)

    def test_dockerfile_lints_clean(self):
        self.assertTrue(os.path.exists(LINT), "dockerfile-utils: npm ci in the build (web/package.json)")
        r = self.lint(DOCKERFILE)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertEqual(r.stdout.strip(), "", "warnings: " + r.stdout)

    def test_the_linter_finds_a_broken_dockerfile(self):
        with tempfile.TemporaryDirectory() as d:
            bad = os.path.join(d, "Dockerfile")
            with open(bad, "w") as f:
                f.write("FROM debian:12\nCOPY\nMAINTAINER someone\n")
            r = self.lint(bad)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("COPY requires at least two arguments", r.stdout)
        self.assertIn("MAINTAINER has been deprecated", r.stdout)

    def test_multi_stage_non_root_volume_entrypoint(self):
        with open(DOCKERFILE) as f:
            text = f.read()
        self.assertRegex(text, r"(?m)^FROM debian:12 AS build$")
        self.assertRegex(text, r"(?m)^FROM debian:12-slim AS runtime$")
        runtime = text[text.index("AS runtime"):]
        self.assertIn("COPY --from=build /stage/ /", runtime)
        self.assertRegex(runtime, r"(?m)^USER hil$")
        self.assertIn('VOLUME ["/runs"]', runtime)
        self.assertIn('ENTRYPOINT ["/usr/local/bin/hil-entrypoint"]', runtime)
        self.assertIn("docker/stage-runtime.sh /build /stage", text)
        for p in runtime_packages():
            r = subprocess.run(["apt-cache", "show", p], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, f"{p} is not a Debian 12 package")


class RuntimeStageTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="hil-stage-")
        cls.root = os.path.join(cls.tmp.name, "root")
        r = subprocess.run([os.path.join(SRC, "docker", "stage-runtime.sh"), BUILD, cls.root],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stdout + r.stderr
        cls.env = {"PATH": os.path.join(cls.root, "usr/bin") + ":/usr/bin:/bin", "HOME": cls.tmp.name}

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def entry(self, *args, cwd=None, timeout=120):
        return subprocess.run([os.path.join(self.root, "usr/local/bin/hil-entrypoint"), *args],
                              capture_output=True, text=True, timeout=timeout, env=self.env,
                              cwd=cwd or self.tmp.name)

    def test_only_the_runtime_component(self):
        usr = os.path.join(self.root, "usr")
        for rel in ("bin/hil", "libexec/hil-bridge/balance_pid", "share/hil-bridge/scenarios/balance_robot.toml",
                    "share/doc/hil-bridge/copyright"):
            self.assertTrue(os.path.exists(os.path.join(usr, rel)), rel)
        self.assertEqual(glob.glob(os.path.join(usr, "include")), [])
        self.assertEqual(glob.glob(os.path.join(usr, "lib", "*", "*.a")), [])
        self.assertEqual(glob.glob(os.path.join(usr, "lib", "*", "cmake")), [])

    def test_entrypoint_runs_the_default_rig_and_passes_other_commands_through(self):
        work = tempfile.mkdtemp(dir=self.tmp.name)
        r = self.entry(cwd=work)  # no arguments: the image's default
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn("result: PASS", r.stdout)
        (summary,) = glob.glob(os.path.join(work, "runs", "*", "summary.json"))
        with open(summary) as f:
            s = json.load(f)
        self.assertTrue(s["provenance"]["preload"].startswith(self.root + "/"), s["provenance"])
        r = self.entry("--version")
        self.assertTrue(r.stdout.startswith("hil-bridge "), r.stdout)
        r = self.entry("echo", "anything else")
        self.assertEqual(r.stdout, "anything else\n")

    def test_every_shared_library_comes_from_the_runtime_stage(self):
        needed = set()
        for path in glob.glob(os.path.join(self.root, "usr", "**", "*"), recursive=True):
            if not os.path.isfile(path) or os.path.islink(path):
                continue
            with open(path, "rb") as f:
                if f.read(4) != b"\x7fELF":
                    continue
            env = dict(self.env, LD_LIBRARY_PATH=os.path.dirname(
                glob.glob(os.path.join(self.root, "usr/lib/*/hil-bridge/libnidaqmx.so.1"))[0]))
            out = subprocess.run(["ldd", path], capture_output=True, text=True, env=env).stdout
            self.assertNotIn("not found", out, path)
            for lib in re.findall(r"=> (/\S+)", out):
                if lib.startswith(self.root):
                    continue
                owner = subprocess.run(["dpkg", "-S", os.path.realpath(lib)], capture_output=True, text=True)
                if owner.returncode != 0:
                    owner = subprocess.run(["dpkg", "-S", lib], capture_output=True, text=True)
                self.assertEqual(owner.returncode, 0, f"{lib} (needed by {path}) is in no package")
                needed.add(owner.stdout.split(":")[0])
        self.assertIn("libssl3", needed)
        missing = needed - runtime_packages() - SLIM_HAS
        self.assertEqual(missing, set(), "the runtime stage does not install these")

    def test_exec_wait_gives_up_naming_the_endpoint(self):
        endpoint = f"tcp:127.0.0.1:{free_tcp_port()}"  # nobody listens there
        r = self.entry("exec", "--wait", "0.5", "--connect", endpoint, "--", "/bin/true")
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        self.assertIn(f"the engine at {endpoint} did not answer in 0.5 s (--wait)", r.stderr)

    def test_compose_emulator_and_controller(self):
        with open(os.path.join(SRC, "docker", "compose.yaml")) as f:
            compose = yaml.safe_load(f)
        emulator = compose["services"]["emulator"]["command"]
        controller = compose["services"]["controller"]["command"]
        self.assertIn("runs:/runs", compose["services"]["emulator"]["volumes"])
        port = free_tcp_port()
        # The compose network's names and the run's length, for a loopback run of 3 s.
        emulator = [a.replace("tcp:0.0.0.0:5025", f"tcp:127.0.0.1:{port}").replace("/runs/", self.tmp.name + "/")
                    for a in emulator] + ["--duration", "3"]
        controller = [a.replace("tcp:emulator:5025", f"tcp:127.0.0.1:{port}")
                      .replace("/usr/libexec", os.path.join(self.root, "usr/libexec")) for a in controller]
        # The controller first: hil exec --wait waits for the emulator to listen.
        env = dict(self.env)
        for k, v in compose["services"]["controller"].get("environment", {}).items():
            env[k] = v.replace("/runs/", self.tmp.name + "/")
        self.assertEqual(env["HIL_TOKEN_FILE"], os.path.join(self.tmp.name, "token"))
        self.assertIn("runs:/runs", compose["services"]["controller"]["volumes"])
        ctl = subprocess.Popen([os.path.join(self.root, "usr/local/bin/hil-entrypoint"), *controller],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
        try:
            emu = self.entry(*emulator, timeout=60)
            out, _ = ctl.communicate(timeout=60)
        finally:
            if ctl.poll() is None:
                ctl.kill()
        self.assertEqual(emu.returncode, 0, emu.stdout + emu.stderr + out)
        self.assertEqual(ctl.returncode, 0, out)
        with open(os.path.join(self.tmp.name, "robot", "summary.json")) as f:
            self.assertEqual(json.load(f)["verdict"]["result"], "PASS")


if __name__ == "__main__":
    unittest.main()
