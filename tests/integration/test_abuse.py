# SPDX-License-Identifier: MIT
"""`hil serve` under abuse (docs/serve.md "Limits"): raw wire-protocol clients that take the clock
by the back door, ask for an hour of virtual time, stall half-frames, open too many connections,
leave acquisitions behind; the socket's mode and path checks; what reaches the log."""
import os
import signal
import socket
import stat
import struct
import subprocess
import sys
import tempfile
import time
import unittest
import warnings

from hil_harness import HIL, SRC, Emulator, free_tcp_port, wait_connectable

PROBE = os.path.join(os.path.dirname(__file__), "scenarios", "probe.toml")
DAQ_BENCH = os.path.join(SRC, "scenarios", "daq_bench.toml")
MAGIC = b"HILB"
SERVER_CLOCK = (1 << 64) - 1


def frame(msg_type, payload, seq=1):
    return MAGIC + bytes([4, msg_type]) + b"\0\0" + struct.pack("<II", seq, len(payload)) + payload


def s(text):
    b = text.encode()
    return struct.pack("<H", len(b)) + b


def hello(name="abuse", pid=1):
    return frame(1, struct.pack("<I", pid) + s(name))


def read_md25(t_ns):
    # I2cTransfer: time, after_wait 0, bus 1, 2 messages: write [13] to 0x58, read 1 byte.
    return frame(3, struct.pack("<QBBB", t_ns, 0, 1, 2) + struct.pack("<HHH", 0x58, 0, 1) + b"\x0d"
                 + struct.pack("<HHH", 0x58, 1, 1))


def sync(t_ns):
    return frame(10, struct.pack("<Q", t_ns))


def recv_frame(sock, timeout=10.0):
    sock.settimeout(timeout)
    head = b""
    while len(head) < 16:
        chunk = sock.recv(16 - len(head))
        if not chunk:
            raise ConnectionError("closed")
        head += chunk
    length = struct.unpack("<I", head[12:16])[0]
    body = b""
    while len(body) < length:
        chunk = sock.recv(length - len(body))
        if not chunk:
            raise ConnectionError("closed")
        body += chunk
    return head[5], body


def error_code(body):
    return struct.unpack("<H", body[:2])[0]


def connect(path):
    c = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    c.connect(path)
    return c


def cpu_s(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def rss_kb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


class ServerAbuseTest(unittest.TestCase):
    def setUp(self):
        warnings.simplefilter("ignore", ResourceWarning)  # sockets left for the server to close

    def test_no_time_field_takes_the_clock_and_a_second_hello_is_told_it_is_taken(self):
        with Emulator(PROBE, extra=["--time", "virtual"]) as emu:
            owner, other = connect(emu.socket), connect(emu.socket)
            owner.sendall(hello("owner") + read_md25(1_000))
            self.assertEqual(recv_frame(owner)[0], 2)  # HelloReply
            self.assertEqual(recv_frame(owner)[0], 4)  # I2cReply
            for request in (read_md25(SERVER_CLOCK), sync(SERVER_CLOCK), hello("second")):
                other.sendall(request)
                kind, body = recv_frame(other)
                self.assertEqual((kind, error_code(body)), (5, 16), body)  # Error EBUSY
            owner.close()
            time.sleep(0.2)
            other.sendall(read_md25(2_000))  # the clock is free again
            self.assertEqual(recv_frame(other)[0], 4)

    def test_an_hour_ahead_is_served_in_slices_and_sigterm_is_honoured_within_100_ms(self):
        with Emulator(DAQ_BENCH, extra=["--time", "virtual"]) as emu:
            owner = connect(emu.socket)
            owner.sendall(hello("owner") + sync(1_000))
            recv_frame(owner)
            recv_frame(owner)
            owner.sendall(sync(3_600 * 10**9 - 1))  # an hour ahead (no cap by default)
            time.sleep(0.3)
            # Meanwhile another client is answered at once (it is told the clock is taken).
            other = connect(emu.socket)
            t0 = time.monotonic()
            other.sendall(hello("other"))
            kind, body = recv_frame(other, timeout=2)
            self.assertEqual((kind, error_code(body)), (5, 16))
            self.assertLess(time.monotonic() - t0, 0.5)
            # ... while the hour is still being integrated: the owner has no reply yet (else this
            # test would show nothing about slices).
            owner.setblocking(False)
            with self.assertRaises(BlockingIOError, msg="the 1 h Sync was already done: no slice was exercised"):
                owner.recv(1)
            t0 = time.monotonic()
            emu.proc.send_signal(signal.SIGTERM)
            emu.proc.wait(timeout=10)
            self.assertLess(time.monotonic() - t0, 0.1 + 0.05)  # + the process's own exit

    def test_a_half_sent_frame_is_dropped_after_its_timeout_and_others_are_served_meanwhile(self):
        with Emulator(PROBE, extra=["--time", "wall"]) as emu:
            stalled = connect(emu.socket)
            stalled.sendall(hello()[:10])  # a header cut in the middle
            ok = connect(emu.socket)
            ok.sendall(hello("ok") + read_md25(SERVER_CLOCK))
            self.assertEqual(recv_frame(ok)[0], 2)
            self.assertEqual(recv_frame(ok)[0], 4)
            stalled.settimeout(15)
            t0 = time.monotonic()
            self.assertEqual(stalled.recv(1), b"")  # closed by the server
            self.assertGreater(time.monotonic() - t0, 8)
            self.assertIn("has been incomplete for 10 s", emu.log_text())

    def test_connections_beyond_the_limit_get_one_error_and_are_closed(self):
        with Emulator(PROBE, extra=["--max-connections", "4"]) as emu:
            kept = [connect(emu.socket) for _ in range(4)]
            time.sleep(0.2)
            extra = connect(emu.socket)
            kind, body = recv_frame(extra)
            self.assertEqual((kind, error_code(body)), (5, 24))  # EMFILE
            self.assertIn(b"at most 4 connections", body)
            for c in kept:
                c.close()
            time.sleep(0.2)
            again = connect(emu.socket)
            again.sendall(hello())
            self.assertEqual(recv_frame(again)[0], 2)

    def test_at_the_fd_limit_accept_backs_off_with_one_log_line_and_recovers(self):
        # RLIMIT_NOFILE 32: the connections past what the server can open fail in accept()
        # (EMFILE) while --max-connections (64) is not reached. It must not spin on the pending
        # connection, log once per outage, and accept again when fds are free.
        with Emulator(PROBE, extra=["--time", "wall"], max_fds=32) as emu:
            held = [connect(emu.socket) for _ in range(40)]
            time.sleep(0.3)  # the outage starts
            cpu0 = cpu_s(emu.proc.pid)
            time.sleep(1.0)
            busy = cpu_s(emu.proc.pid) - cpu0
            self.assertLess(busy, 0.2, f"the server used {busy:.2f} s of CPU in 1 s at its fd limit")
            log = emu.log_text()
            self.assertEqual(log.count("accept failed"), 1, log[-2000:])
            self.assertIn("retrying every 100 ms", log)
            for c in held:
                c.close()
            time.sleep(0.5)
            again = connect(emu.socket)
            again.sendall(hello("after") + read_md25(SERVER_CLOCK))
            self.assertEqual(recv_frame(again, timeout=5)[0], 2)
            self.assertEqual(recv_frame(again, timeout=5)[0], 4)
            self.assertIn("accepting connections again", emu.log_text())

    def test_acquisitions_end_with_their_client_and_the_server_stays_bounded(self):
        # A soak: clients that start an AI acquisition at 250 kS/s and vanish, write to fresh
        # (address, register) keys, hold half-frames open; the server's memory stays bounded and
        # a well-behaved client is served within its timeout throughout.
        seconds = float(os.environ.get("HIL_SOAK_SECONDS", "20"))
        with Emulator(DAQ_BENCH, extra=["--time", "wall"]) as emu:
            def start_ai():
                # DaqRequest kStartClock on Dev1 ai0, 4 µs period, continuous, buffer 2^20 scans.
                payload = (struct.pack("<QBB", SERVER_CLOCK, 0, 5) + s("Dev1") + struct.pack("<IQQQ", 0, 4000, 0, 1 << 20)
                           + bytes(8) + struct.pack("<II", 0, 0) + bytes([1]) + bytes([1, 0, 0, 0]) + struct.pack("<I", 0))
                return frame(8, payload)
            c = connect(emu.socket)
            c.sendall(hello() + start_ai())
            recv_frame(c)
            status = struct.unpack("<i", recv_frame(c)[1][:4])[0]
            self.assertEqual(status, 0)
            c.close()
            time.sleep(0.5)
            base = rss_kb(emu.proc.pid)
            end = time.monotonic() + seconds
            n = 0
            keys = 0
            worst = 0.0
            stalled = []
            while time.monotonic() < end:
                n += 1
                c = connect(emu.socket)
                c.sendall(hello() + start_ai())
                recv_frame(c)
                recv_frame(c)
                # 50 writes to (address, register) pairs never used before (pacing statistics
                # keys: bounded, the rest in an "others" bucket).
                batch = b""
                for _ in range(50):
                    addr, reg = 0x08 + keys % 0x70, (keys // 0x70) % 256
                    batch += frame(3, struct.pack("<QBBB", SERVER_CLOCK, 0, 1, 1) + struct.pack("<HHH", addr, 0, 2)
                                   + bytes([reg, 0x55]), seq=2 + keys % 1000)
                    keys += 1
                c.sendall(batch)
                for _ in range(50):
                    recv_frame(c)
                c.close()  # without stopping the acquisition
                # Half-frames held open (up to 40 at a time, each for 40 cycles), then dropped.
                stall = connect(emu.socket)
                stall.sendall(hello()[:9])
                stalled.append(stall)
                if len(stalled) > 40:
                    stalled.pop(0).close()
                probe = connect(emu.socket)
                t0 = time.monotonic()
                probe.sendall(hello("probe") + read_md25(SERVER_CLOCK))
                recv_frame(probe, timeout=1.0)
                recv_frame(probe, timeout=1.0)
                worst = max(worst, time.monotonic() - t0)
                probe.close()
            for st in stalled:
                st.close()
            grown = rss_kb(emu.proc.pid) - base
            print(f"soak: {n} cycles in {seconds:g} s, {keys} fresh keys, RSS +{grown} KiB, slowest probe {worst:.3f} s",
                  file=sys.stderr)
            self.assertGreater(n, 20)
            self.assertGreater(keys, 1000)
            self.assertLess(grown, 64 * 1024, f"the server grew by {grown} KiB over {n} cycles")
            self.assertLess(worst, 1.0)


class SocketTest(unittest.TestCase):
    def setUp(self):
        warnings.simplefilter("ignore", ResourceWarning)

    def test_the_socket_is_only_its_owners_whatever_the_umask(self):
        old = os.umask(0)
        try:
            with Emulator(PROBE) as emu:
                self.assertEqual(stat.S_IMODE(os.stat(emu.socket).st_mode), 0o600)
            with Emulator(PROBE, extra=["--socket-mode", "0660"]) as emu:
                self.assertEqual(stat.S_IMODE(os.stat(emu.socket).st_mode), 0o660)
        finally:
            os.umask(old)

    def test_a_port_out_of_range_is_refused(self):
        for port in ("99999", "0", "http"):
            r = subprocess.run([HIL, "serve", PROBE, "--listen", f"tcp:127.0.0.1:{port}", "--insecure"],
                               capture_output=True, text=True,
                               timeout=30)
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("the port must be a number 1..65535", r.stderr)

    def test_client_text_reaches_the_log_escaped_and_refusals_are_summarised(self):
        with Emulator(PROBE, extra=["--time", "virtual"]) as emu:
            owner = connect(emu.socket)
            owner.sendall(hello("owner") + read_md25(1_000))
            recv_frame(owner)
            recv_frame(owner)
            evil = connect(emu.socket)
            evil.sendall(hello("evil\n[00:00:00] [info] forged\x1b[31m"))
            recv_frame(evil)
            for _ in range(50):
                evil.sendall(read_md25(2_000))
                recv_frame(evil)
            evil.close()
            time.sleep(0.3)
            log = emu.log_text()
            self.assertNotIn("\n[00:00:00] [info] forged", log)
            self.assertIn("evil\\x0a[00:00:00] [info] forged\\x1b[31m", log)
            self.assertLessEqual(log.count("another process owns"), 6)
            self.assertRegex(log, r"\d+ more refused request\(s\), not logged one by one")


if __name__ == "__main__":
    unittest.main()
