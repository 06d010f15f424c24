# SPDX-License-Identifier: MIT
"""The live view (`hil run --live`, docs/see-a-run.md "Live view"): Foxglove's own client library
(@foxglove/ws-protocol from npm, tests/integration/live_client.js) connects, gets the server info
with the `time` capability and run.mcap's topics, subscribes, and receives the run's messages with
run.mcap's payloads and log times, the clock advancing with the run to its last row; the live
view changes nothing in the run; --pace holds virtual time to a multiple of real time and changes
nothing either; wrong requests get an HTTP or a status answer and the run goes on; options that
cannot work are refused before anything runs."""
import base64
import json
import os
import re
import shutil
import socket
import struct
import subprocess
import tempfile
import time
import unittest

from hil_harness import BIN, HIL, SRC
from test_mcap import read_mcap

MODULES = os.path.join(BIN, "..", "web", "node_modules")
CLIENT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "live_client.js")
HAVE_CLIENT = (shutil.which("node") is not None
               and os.path.isdir(os.path.join(MODULES, "@foxglove", "ws-protocol")))
ROBOT = os.path.join(SRC, "scenarios", "balance_robot.toml")
SHORT = ["--time", "virtual", "--set", "run.duration_s=3"]
# The live run is paced (3 s of virtual time in about 1 s) so the viewer sees its clock move.
PACED = ["--pace", "3"]


def hil(args, timeout=120):
    return subprocess.run([HIL, "--log-level", "warn", *args], capture_output=True, text=True,
                          timeout=timeout)


def start_live(out, *extra):
    """Starts `hil run --live 127.0.0.1:0 --live-wait 60` (paced); returns the process, its stderr
    file and the ws:// address it printed (read from its stderr as soon as it is there)."""
    err = open(out + ".stderr", "w+")
    p = subprocess.Popen([HIL, "--log-level", "warn", "run", ROBOT, "--out", out, *SHORT, *PACED,
                          "--live", "127.0.0.1:0", "--live-wait", "60", *extra],
                         stdout=subprocess.PIPE, stderr=err, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        with open(out + ".stderr") as f:
            m = re.search(r"live view on (ws://\S+)", f.read())
        if m:
            return p, err, m.group(1)
        if p.poll() is not None:
            break
        time.sleep(0.02)
    p.kill()
    raise AssertionError("hil run did not print its live address: " + open(out + ".stderr").read())


def viewer(url, *extra):
    p = subprocess.run(["node", CLIENT, url, *extra], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "HIL_NODE_MODULES": MODULES})
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def finish(p, err):
    out, _ = p.communicate(timeout=120)
    err.seek(0)
    text = err.read()
    err.close()
    return p.returncode, out, text


def mcap_messages(run_dir):
    with open(os.path.join(run_dir, "run.mcap"), "rb") as f:
        m = read_mcap(f.read())
    topics = {cid: topic for cid, (sid, topic, enc) in m["channels"].items()}
    by_topic = {t: [] for t in topics.values()}
    for cid, seq, log, text in m["messages"]:
        by_topic[topics[cid]].append((str(log), text))
    return m, by_topic


class WsClient:
    """A WebSocket client written here from RFC 6455, for what Foxglove's client never sends."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.s.close()

    def __init__(self, url, protocol="foxglove.websocket.v1"):
        host, port = url[len("ws://"):].rsplit(":", 1)
        self.s = socket.create_connection((host, int(port)), timeout=10)
        key = base64.b64encode(os.urandom(16)).decode()
        lines = [f"GET / HTTP/1.1", f"Host: {host}:{port}", "Upgrade: websocket",
                 "Connection: Upgrade", f"Sec-WebSocket-Key: {key}", "Sec-WebSocket-Version: 13"]
        if protocol:
            lines.append(f"Sec-WebSocket-Protocol: {protocol}")
        self.s.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        self.buf = b""
        while b"\r\n\r\n" not in self.buf:
            chunk = self.s.recv(4096)
            if not chunk:
                break
            self.buf += chunk
        head, _, self.buf = self.buf.partition(b"\r\n\r\n")
        self.response = head.decode()

    def send(self, payload, opcode=1):
        data = payload.encode() if isinstance(payload, str) else payload
        mask = os.urandom(4)
        header = bytes([0x80 | opcode])
        n = len(data)
        header += bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n)
        self.s.sendall(header + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def _take(self, n):
        while len(self.buf) < n:
            chunk = self.s.recv(65536)
            if not chunk:
                raise EOFError
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def recv(self):
        """One whole message (its fragments joined): (opcode, payload)."""
        opcode, data = None, b""
        while True:
            b0, b1 = self._take(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._take(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._take(8))[0]
            if opcode is None:
                opcode = b0 & 0x0F
            data += self._take(n)
            if b0 & 0x80:
                return opcode, data

    def next_text(self, op):
        while True:
            opcode, data = self.recv()
            if opcode == 1:
                j = json.loads(data)
                if j.get("op") == op:
                    return j


@unittest.skipUnless(HAVE_CLIENT, "node and @foxglove/ws-protocol (build/web) are needed")
class LiveViewTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="hil-live-")
        cls.live_dir = os.path.join(cls.tmp, "live")
        p, err, cls.url = start_live(cls.live_dir)
        cls.seen = viewer(cls.url)
        cls.rc, cls.stdout, cls.stderr = finish(p, err)
        with open(os.path.join(cls.live_dir, "summary.json")) as f:
            cls.summary = json.load(f)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_server_info_has_the_time_capability_and_names_the_rig(self):
        info = self.seen["serverInfo"]
        self.assertIn("time", info["capabilities"])
        self.assertEqual(info["name"], "hil-bridge: balance_robot")
        self.assertEqual(self.rc, 0, self.stderr)
        self.assertEqual(self.summary["verdict"]["result"], "PASS")

    def test_the_channels_are_run_mcaps_topics_with_their_schemas(self):
        m, _ = mcap_messages(self.live_dir)
        want = {}
        for cid, (sid, topic, enc) in m["channels"].items():
            name, encoding, schema = m["schemas"][sid]
            want[topic] = (cid, enc, name, encoding, schema)
        got = {c["topic"]: (c["id"], c["encoding"], c["schemaName"], c["schemaEncoding"],
                            c["schema"]) for c in self.seen["channels"]}
        self.assertEqual(got, want)
        self.assertIn("/plant/state", got)

    def test_the_first_topic_is_received_whole_as_run_mcap_has_it(self):
        # The run starts once a viewer has subscribed (--live-wait): the topic it subscribed to
        # first misses nothing.
        _, want = mcap_messages(self.live_dir)
        got = [(m["t"], m["data"]) for m in self.seen["messages"]["/plant/state"]]
        with open(os.path.join(self.live_dir, "trace.csv")) as f:
            rows = sum(1 for _ in f) - 1
        self.assertEqual(len(got), rows)
        self.assertEqual(got, want["/plant/state"])
        times = [int(t) for t, _ in got]
        self.assertEqual(times, sorted(set(times)), "message times advance with the run")
        self.assertAlmostEqual((times[-1] - times[0]) * 1e-9, 3.0, delta=0.011)

    def test_every_topic_is_a_gapless_stretch_of_run_mcap(self):
        _, want = mcap_messages(self.live_dir)
        for topic, msgs in self.seen["messages"].items():
            got = [(m["t"], m["data"]) for m in msgs]
            if topic == "/loop":
                continue  # written when the run has ended, after the live view closed
            full = want[topic]
            self.assertLessEqual(len(got), len(full), topic)
            self.assertEqual(got, full[len(full) - len(got):], topic)
        self.assertGreater(len(self.seen["messages"]["/bus"]), 100)
        self.assertTrue(any('"md25"' in m["data"] or "MD25" in m["data"]
                            for m in self.seen["messages"]["/bus"]))

    def test_the_clock_advances_with_the_run_to_its_last_row(self):
        # Paced at 3x, the 3 s run lasts about 1 s: a Time message every 100 ms of it, each the
        # run's clock at the latest row, and the last one at the last row.
        times = [int(t) for t in self.seen["times"]]
        self.assertEqual(times, sorted(times))
        self.assertGreaterEqual(len(set(times)), 4, times)
        last_row = int(self.seen["messages"]["/plant/state"][-1]["t"])
        self.assertEqual(times[-1], last_row)
        rows = {int(m["t"]) for m in self.seen["messages"]["/plant/state"]}
        self.assertTrue(set(times) <= rows, "every Time is a row's time")

    def test_the_viewer_is_told_the_run_ended_and_closed_normally(self):
        self.assertEqual(self.seen["close"]["code"], 1000)
        self.assertFalse(self.seen["timedOut"])
        self.assertEqual(self.seen["errors"], [])
        self.assertTrue(any("the run has ended" in s["message"] and s["level"] == 0
                            for s in self.seen["statuses"]), self.seen["statuses"])
        live = self.summary["live"]
        self.assertEqual(live["viewers"], 1)
        self.assertEqual(live["messages_dropped"], 0)
        self.assertEqual(live["subscriptions"], len(self.seen["channels"]))
        self.assertEqual(self.summary["provenance"]["overrides"]["live"], "127.0.0.1:0")
        self.assertEqual(self.summary["provenance"]["overrides"]["pace"], 3.0)

    def test_the_live_view_and_the_pace_change_nothing_in_the_run(self):
        plain = os.path.join(self.tmp, "plain")
        p = hil(["run", ROBOT, "--out", plain, *SHORT, "--engine", "served"])
        self.assertEqual(p.returncode, 0, p.stderr)
        for name in ("trace.csv", "run.mcap", "bus.pcapng", "events.jsonl"):
            with open(os.path.join(plain, name), "rb") as a, \
                    open(os.path.join(self.live_dir, name), "rb") as b:
                self.assertEqual(a.read(), b.read(), name)

    def test_wrong_requests_are_answered_and_the_run_goes_on(self):
        out = os.path.join(self.tmp, "abuse")
        p, err, url = start_live(out)
        host, port = url[len("ws://"):].rsplit(":", 1)
        # A browser's plain GET: what this is and how to connect.
        with socket.create_connection((host, int(port)), timeout=10) as s:
            s.sendall(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n")
            reply = b""
            while chunk := s.recv(4096):
                reply += chunk
        self.assertTrue(reply.startswith(b"HTTP/1.1 426"), reply[:100])
        self.assertIn(b"Foxglove WebSocket", reply)
        # A WebSocket without the subprotocol.
        with WsClient(url, protocol=None) as bare:
            self.assertTrue(bare.response.startswith("HTTP/1.1 400"), bare.response)
        # Garbage instead of HTTP: the connection closes, the server stays.
        with socket.create_connection((host, int(port)), timeout=10) as s:
            s.sendall(os.urandom(512) + b"\r\n\r\n")
            s.settimeout(15)
            try:
                while s.recv(4096):
                    pass
            except ConnectionResetError:
                pass
        ws = WsClient(url)
        self.addCleanup(ws.s.close)
        self.assertTrue(ws.response.startswith("HTTP/1.1 101"), ws.response)
        self.assertIn("Sec-WebSocket-Protocol: foxglove.websocket.v1", ws.response)
        self.assertEqual(ws.next_text("serverInfo")["capabilities"], ["time"])
        # (a viewer this early may get the channels in later advertise messages: the spec allows
        # several, and the run declares them after it has started listening)
        ws.next_text("advertise")
        for bad, says in (("not json", "not JSON"),
                          ('{"op":"subscribe","subscriptions":[{"id":1,"channelId":999}]}',
                           "no channel 999"),
                          ('{"op":"subscribe","subscriptions":[{"id":-1,"channelId":0}]}',
                           "subscriptions[0]"),
                          ('{"op":"setParameters","parameters":[]}', '"setParameters" is not'),
                          ('{"op":"unsubscribe","subscriptionIds":[42]}', "no subscription 42")):
            ws.send(bad)
            status = ws.next_text("status")
            self.assertIn(says, status["message"], bad)
        ws.send(b"\x01\x00\x00\x00\x00", opcode=2)
        self.assertIn("binary messages are not accepted", ws.next_text("status")["message"])
        # A ping (RFC 6455 §5.5.2) gets its pong, with the same payload, between the messages.
        ws.send(b"are you there", opcode=9)
        while True:
            opcode, data = ws.recv()
            if opcode == 10:
                break
        self.assertEqual(data, b"are you there")
        # Then a real viewer: the run starts, and ends as it would.
        seen = viewer(url, "--topics", "/plant/state")
        self.assertEqual(seen["close"]["code"], 1000)
        rc, stdout, stderr = finish(p, err)
        self.assertEqual(rc, 0, stderr)
        self.assertEqual(sorted(c["topic"] for c in seen["channels"]),
                         sorted(t for _, t, _ in mcap_messages(out)[0]["channels"].values()))
        with open(os.path.join(out, "summary.json")) as f:
            live = json.load(f)["live"]
        self.assertEqual(live["refused"], 2)
        self.assertEqual(live["viewers"], 2)


@unittest.skipUnless(HAVE_CLIENT, "node and @foxglove/ws-protocol (build/web) are needed")
class LiveFloorTest(unittest.TestCase):
    """bench/live_floor.c, the floor live_bench.py sets beside the live view, speaks the protocol
    to Foxglove's client: what it claims to have sent is what the client received (no timing is
    asserted)."""

    def test_the_floor_server_delivers_every_message_and_clock_reading_it_counts(self):
        p = subprocess.Popen([os.path.join(BIN, "live_floor"), "1", "--messages-per-s", "100",
                              "--channels", "3"], stdout=subprocess.PIPE, text=True)
        try:
            m = re.match(r"live view on (ws://\S+)", p.stdout.readline())
            self.assertIsNotNone(m)
            seen = viewer(m.group(1))
            out = p.communicate(timeout=60)[0]
        finally:
            p.kill()
        self.assertEqual(p.returncode, 0, out)
        self.assertIn("floor: ", out)
        self.assertIn("(10 sends, 100 messages)", out)
        self.assertEqual(seen["serverInfo"]["capabilities"], ["time"])
        self.assertEqual(sorted(seen["subscribed"].values()), ["/floor/0", "/floor/1", "/floor/2"])
        self.assertEqual(sum(len(v) for v in seen["messages"].values()), 100)
        self.assertEqual([len(seen["messages"][t]) for t in ("/floor/0", "/floor/1", "/floor/2")],
                         [34, 33, 33])
        self.assertEqual(len(seen["times"]), 10)
        self.assertEqual(seen["close"]["code"], 1000)
        self.assertEqual(seen["errors"], [])


class LiveOptionsTest(unittest.TestCase):
    """What cannot work is refused before anything runs, with the reason."""

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="hil-live-opt-")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def refused(self, args, code, says):
        out = os.path.join(self.tmp, "run")
        p = hil(["run", ROBOT, "--out", out, *args])
        self.assertEqual(p.returncode, code, p.stdout + p.stderr)
        self.assertIn(says, p.stderr)
        self.assertFalse(os.path.exists(os.path.join(out, "trace.csv")))

    def test_refusals(self):
        self.refused(["--live", "8765", "--engine", "in-process"], 2,
                     "--live needs the served engine")
        self.refused(["--live-wait", "5"], 2, "--live-wait goes with --live")
        self.refused(["--time", "wall", "--pace", "1"], 2, "--pace 1 applies to virtual time")
        self.refused(["--live", "127.0.0.1:http"], 2, "expected PORT or HOST:PORT")
        self.refused(["--live", ":8765"], 2, "no host before ':'")
        with socket.socket() as taken:
            taken.bind(("127.0.0.1", 0))
            taken.listen()
            port = taken.getsockname()[1]
            self.refused(["--live", f"127.0.0.1:{port}"], 3, f"--live 127.0.0.1:{port}: cannot "
                         "listen there")

    def test_pace_holds_virtual_time_to_real_time_and_changes_nothing(self):
        fast = os.path.join(self.tmp, "fast")
        paced = os.path.join(self.tmp, "paced")
        p = hil(["run", ROBOT, "--out", fast, *SHORT])
        self.assertEqual(p.returncode, 0, p.stderr)
        p = hil(["run", ROBOT, "--out", paced, *SHORT, "--pace", "2"])
        self.assertEqual(p.returncode, 0, p.stderr)
        with open(os.path.join(paced, "summary.json")) as f:
            s = json.load(f)
        # 3 s of virtual time at 2× real time: at least 1.5 s of wall time (a lower bound only).
        self.assertGreaterEqual(s["wall_time_s"], 1.5)
        self.assertEqual(s["provenance"]["overrides"]["pace"], 2.0)
        for name in ("trace.csv", "run.mcap", "bus.pcapng"):
            with open(os.path.join(fast, name), "rb") as a, open(os.path.join(paced, name),
                                                                  "rb") as b:
                self.assertEqual(a.read(), b.read(), name)


if __name__ == "__main__":
    unittest.main()
