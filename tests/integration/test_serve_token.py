# SPDX-License-Identifier: MIT
"""hil serve over TCP needs its token (docs/serve.md): without it, or with a wrong one, a client
is refused with a message that says what to do, and the server logs it; three failures in a row
make the address wait; the right token, from HIL_TOKEN_FILE or HIL_TOKEN, works as over the unix
socket; the token file is made 0600 and one others can read is refused; --insecure is for
loopback only."""
import os
import socket
import stat
import subprocess
import tempfile
import time
import unittest

from hil_harness import BENCH, HIL, free_tcp_port, wait_connectable
from test_abuse import hello, read_md25, recv_frame

ERROR = 5  # MessageType Error (protocol/WIRE.md)


def i2cget(endpoint, env):
    return subprocess.run([HIL, "exec", "--connect", endpoint, "--", "i2cget", "-y", "1", "0x58", "13"],
                          capture_output=True, text=True, timeout=60, env=env)


class TokenTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-token-")
        self.token_file = os.path.join(self.tmp.name, "config", "token")
        self.port = free_tcp_port()
        self.endpoint = f"tcp:127.0.0.1:{self.port}"
        self.log = open(os.path.join(self.tmp.name, "serve.log"), "w")
        self.server = subprocess.Popen([HIL, "serve", BENCH, "--listen", self.endpoint, "--token-file", self.token_file],
                                       stdout=self.log, stderr=subprocess.STDOUT)
        wait_connectable(self.endpoint)
        self.env = {k: v for k, v in os.environ.items() if not k.startswith("HIL_TOKEN")}

    def tearDown(self):
        self.server.terminate()
        self.server.wait(timeout=30)
        self.log.close()
        self.tmp.cleanup()

    def server_log(self):
        with open(os.path.join(self.tmp.name, "serve.log")) as f:
            return f.read()

    def test_the_token_file_is_made_private_and_named(self):
        st = os.stat(self.token_file)
        self.assertEqual(stat.S_IMODE(st.st_mode), 0o600)
        with open(self.token_file) as f:
            self.assertRegex(f.read(), r"^[0-9a-f]{64}\n$")
        self.assertIn(f"TCP clients must give the token in {self.token_file}", self.server_log())

    def test_without_the_token_a_client_is_refused_and_told_why(self):
        r = i2cget(self.endpoint, self.env)
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        self.assertIn("needs its token and got no token", r.stderr)
        self.assertIn("HIL_TOKEN_FILE", r.stderr)
        r = i2cget(self.endpoint, dict(self.env, HIL_TOKEN="not-the-token-at-all"))
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        self.assertIn("got a wrong token", r.stderr)
        log = self.server_log()
        self.assertIn("refused: no token (1 failed attempt(s) in a row)", log)
        self.assertIn("refused: a wrong token (2 failed attempt(s) in a row)", log)

    def test_the_token_from_a_file_or_the_environment_works(self):
        r = i2cget(self.endpoint, dict(self.env, HIL_TOKEN_FILE=self.token_file))
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertEqual(r.stdout.strip(), "0x01")
        with open(self.token_file) as f:
            token = f.read().strip()
        r = i2cget(self.endpoint, dict(self.env, HIL_TOKEN=token))
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertEqual(r.stdout.strip(), "0x01")

    def test_a_request_before_hello_is_refused_and_the_connection_closed(self):
        with socket.create_connection(("127.0.0.1", self.port), timeout=10) as s:
            s.sendall(read_md25(1))
            frame_type, body = recv_frame(s)
            self.assertEqual(frame_type, ERROR)
            self.assertIn(b"a request before its Hello", body)
            self.assertEqual(s.recv(1), b"")  # closed

    def test_three_failures_make_the_address_wait(self):
        for _ in range(3):
            with socket.create_connection(("127.0.0.1", self.port), timeout=10) as s:
                s.sendall(hello("guess"))
                self.assertEqual(recv_frame(s)[0], ERROR)
        # Even the right token waits now...
        r = i2cget(self.endpoint, dict(self.env, HIL_TOKEN_FILE=self.token_file))
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        self.assertIn("too many failed attempts from 127.0.0.1: try again in 1 s", r.stderr)
        self.assertIn("127.0.0.1 refused for 1 s", self.server_log())
        # ...and is let in once the second has passed.
        deadline = time.monotonic() + 10
        while True:
            r = i2cget(self.endpoint, dict(self.env, HIL_TOKEN_FILE=self.token_file))
            if r.returncode == 0 or time.monotonic() > deadline:
                break
            time.sleep(0.2)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)


class TokenOptionsTest(unittest.TestCase):
    def serve(self, *args):
        return subprocess.run([HIL, "serve", BENCH, *args], capture_output=True, text=True, timeout=30)

    def test_a_token_file_others_can_read_is_refused(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "token")
            with open(path, "w") as f:
                f.write("0123456789abcdef0123456789abcdef\n")
            os.chmod(path, 0o644)
            r = self.serve("--listen", f"tcp:127.0.0.1:{free_tcp_port()}", "--token-file", path)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("can be read by others (mode 0644): chmod 600 it", r.stderr)

    def test_insecure_is_for_loopback_only(self):
        r = self.serve("--listen", f"tcp:0.0.0.0:{free_tcp_port()}", "--insecure")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("--insecure serves without a token on loopback addresses only", r.stderr)
        r = self.serve("--listen", "unix:/tmp/x.sock", "--insecure")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("--insecure and --token-file are for --listen tcp:HOST:PORT", r.stderr)

    def test_insecure_loopback_needs_no_token(self):
        port = free_tcp_port()
        endpoint = f"tcp:127.0.0.1:{port}"
        p = subprocess.Popen([HIL, "serve", BENCH, "--listen", endpoint, "--insecure"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
        try:
            wait_connectable(endpoint)
            env = {k: v for k, v in os.environ.items() if not k.startswith("HIL_TOKEN")}
            r = i2cget(endpoint, env)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        finally:
            p.terminate()
            p.wait(timeout=30)


if __name__ == "__main__":
    unittest.main()
