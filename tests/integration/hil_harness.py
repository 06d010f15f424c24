# SPDX-License-Identifier: MIT
"""Starts `hil serve` on a private socket and runs programs through `hil exec`."""
import os
import resource
import signal
import socket
import subprocess
import tempfile
import time
import unittest

BIN = os.environ.get("HIL_BIN_DIR", os.path.join(os.path.dirname(__file__), "../../build/bin"))
SRC = os.environ.get("HIL_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "../.."))
HIL = os.path.join(BIN, "hil")
BENCH = os.path.join(SRC, "scenarios", "md25_bench.toml")


def free_tcp_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_connectable(endpoint, timeout=10.0):
    """Polls until the server accepts connections (readiness, not a fixed sleep)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if endpoint.startswith("tcp:"):
                host, port = endpoint[4:].rsplit(":", 1)
                socket.create_connection((host, int(port)), timeout=1).close()
            else:
                with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
                    s.connect(endpoint[5:])
            return
        except OSError:
            time.sleep(0.01)
    raise TimeoutError(f"hil serve did not start listening on {endpoint}")


class Emulator:
    """`with Emulator() as emu:` serves a scenario for the duration of the block."""

    def __init__(self, scenario=BENCH, extra=(), tcp=False, max_fds=None):
        self.max_fds = max_fds  # RLIMIT_NOFILE of the server, to reach its fd limit on purpose
        self.scenario = scenario
        self.extra = list(extra)
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-test-")
        self.socket = os.path.join(self.tmp.name, "hil.sock")
        self.endpoint = f"tcp:127.0.0.1:{free_tcp_port()}" if tcp else "unix:" + self.socket
        # TCP needs hil serve's token (docs/serve.md): a file of the test's own, given to clients.
        self.env = dict(os.environ)
        if tcp:
            self.token_file = os.path.join(self.tmp.name, "token")
            fd = os.open(self.token_file, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            os.write(fd, os.urandom(24).hex().encode() + b"\n")
            os.close(fd)
            self.extra += ["--token-file", self.token_file]
            self.env["HIL_TOKEN_FILE"] = self.token_file
        self.log = os.path.join(self.tmp.name, "serve.log")
        self.proc = None

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.stop()
        self.tmp.cleanup()

    def start(self):
        self.log_file = open(self.log, "w")
        self.proc = subprocess.Popen(
            [HIL, "--log-level", "debug", "serve", self.scenario, "--listen", self.endpoint] + self.extra,
            stdout=self.log_file, stderr=subprocess.STDOUT,
            preexec_fn=(lambda: resource.setrlimit(resource.RLIMIT_NOFILE, (self.max_fds, self.max_fds)))
            if self.max_fds else None)
        wait_connectable(self.endpoint)

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc:
            self.log_file.close()

    def log_text(self):
        with open(self.log) as f:
            return f.read()

    def command(self, argv):
        return [HIL, "exec", "--connect", self.endpoint, "--"] + list(argv)

    def run(self, argv, timeout=60, check=False):
        """Runs argv through the bridge; returns CompletedProcess with text output."""
        return subprocess.run(self.command(argv), capture_output=True, text=True, timeout=timeout, check=check,
                              env=self.env)

    def python(self, code, timeout=60):
        return self.run(["/usr/bin/python3", "-c", code], timeout=timeout)


class SharedEmulatorTest(unittest.TestCase):
    """One emulator for all tests of a class (device state carries over between them)."""

    @classmethod
    def setUpClass(cls):
        cls.emu = Emulator().__enter__()

    @classmethod
    def tearDownClass(cls):
        cls.emu.__exit__(None, None, None)
