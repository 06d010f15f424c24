# SPDX-License-Identifier: MIT
"""Bad input and failures: errno checks, an absent/killed/hung emulator, garbage frames."""
import os
import re
import signal
import socket
import struct
import subprocess
import time
import unittest

from hil_harness import BIN, HIL, Emulator


class ErrnoTest(unittest.TestCase):
    def test_i2c_dev_argument_checks_and_adapter_errors(self):
        with Emulator() as emu:
            r = emu.run([os.path.join(BIN, "i2c_errno_probe")])
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            self.assertIn("0 failure(s)", r.stdout)
            self.assertGreaterEqual(r.stdout.count("\nok "), 30)


class EmulatorFailureTest(unittest.TestCase):
    def test_absent_emulator_gives_one_clear_line_and_no_hang(self):
        path = "/tmp/hil-test-no-such-emulator.sock"
        t0 = time.monotonic()
        r = subprocess.run([HIL, "exec", "--connect", "unix:" + path, "--", "i2cget", "-y", "1", "0x58", "0"],
                           capture_output=True, text=True, timeout=20)
        self.assertLess(time.monotonic() - t0, 10)
        self.assertNotEqual(r.returncode, 0)
        lines = [l for l in r.stderr.splitlines() if l.startswith("hil-bridge:")]
        self.assertEqual(len(lines), 1, r.stderr)
        self.assertIn("cannot reach the emulator at unix:" + path, lines[0])
        self.assertIn("No such file or directory", lines[0])

    def start_probe(self, emu, timeout_10ms, later_10ms=None):
        args = [str(timeout_10ms)] + ([str(later_10ms)] if later_10ms is not None else [])
        p = subprocess.Popen(emu.command([os.path.join(BIN, "i2c_loop_probe"), *args]),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.assertEqual(p.stdout.readline().strip(), "ready")
        return p

    def test_killed_emulator_makes_calls_fail_with_eio_within_the_timeout(self):
        with Emulator() as emu:
            probe = self.start_probe(emu, 100)  # I2C_TIMEOUT 100 × 10 ms = 1 s
            emu.proc.send_signal(signal.SIGKILL)
            emu.proc.wait()
            out, err = probe.communicate(timeout=10)
            m = re.search(r"failed errno=(\d+) .* after ([0-9.]+) s, (\d+) good reads", out)
            self.assertIsNotNone(m, out + err)
            self.assertEqual(int(m.group(1)), 5)  # EIO
            self.assertLess(float(m.group(2)), 1.0)
            self.assertIn("hil-bridge: lost the emulator", err)

    def test_hung_emulator_times_out_after_the_configured_i2c_timeout(self):
        with Emulator() as emu:
            probe = self.start_probe(emu, 20, 260)  # 200 ms, then 2.6 s
            emu.proc.send_signal(signal.SIGSTOP)
            try:
                out, err = probe.communicate(timeout=10)
            finally:
                emu.proc.send_signal(signal.SIGCONT)
            m = re.search(r"failed errno=(\d+) .* after ([0-9.]+) s", out)
            self.assertIsNotNone(m, out + err)
            self.assertEqual(int(m.group(1)), 110)  # ETIMEDOUT: the adapter gave up
            self.assertGreaterEqual(float(m.group(2)), 0.19)
            self.assertLess(float(m.group(2)), 1.0)
            self.assertIn("did not answer in time", err)
            # Every later call reconnects to the hung server and waits for its Hello exactly as
            # long as the fd's I2C_TIMEOUT (not a fixed 2 s): 200 ms, then 2.6 s.
            later = re.findall(r"then #(\d) errno=(\d+) after ([0-9.]+) s", out)
            self.assertEqual([(k, int(e)) for k, e, _ in later], [("1", 110), ("2", 110)], out + err)
            self.assertGreaterEqual(float(later[0][2]), 0.19)
            self.assertLess(float(later[0][2]), 1.5)
            self.assertGreaterEqual(float(later[1][2]), 2.59)
            self.assertLess(float(later[1][2]), 5.0)


class GarbageTest(unittest.TestCase):
    def raw(self, emu, payload, close_early=False):
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        s.settimeout(5)
        s.connect(emu.socket)
        s.sendall(payload)
        if close_early:
            s.close()
            return None
        try:
            data = s.recv(100)
        except ConnectionResetError:
            data = b""  # closed with unread input: the peer sees a reset instead of EOF
        s.close()
        return data

    def test_garbage_frames_close_that_connection_and_the_server_keeps_serving(self):
        with Emulator() as emu:
            # A long-lived client that stays connected across the garbage.
            keeper = subprocess.Popen(emu.command(["/usr/bin/python3", "-c",
                "import smbus, sys\n"
                "b = smbus.SMBus(1)\n"
                "print(b.read_byte_data(0x68, 0x75), flush=True)\n"
                "sys.stdin.readline()\n"
                "print(b.read_byte_data(0x68, 0x75), flush=True)\n"]),
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
            self.assertEqual(keeper.stdout.readline().strip(), "104")
            self.assertEqual(self.raw(emu, b"GARBAGE!" * 4), b"")               # bad magic
            self.assertEqual(self.raw(emu, b"HILB\x09\x03\x00\x00" + bytes(8)), b"")  # bad version
            self.assertEqual(self.raw(emu, b"HILB\x01\x03\x00\x00" + struct.pack("<II", 1, 1 << 30)), b"")
            # A transfer frame claiming 0 messages.
            self.assertEqual(self.raw(emu, b"HILB\x01\x03\x00\x00" + struct.pack("<II", 1, 2) + b"\x01\x00"), b"")
            # A client that dies mid-frame.
            self.raw(emu, b"HILB\x01\x03\x00\x00" + struct.pack("<II", 1, 50) + b"\x01\x01", close_early=True)
            keeper.stdin.write("\n")
            keeper.stdin.flush()
            self.assertEqual(keeper.stdout.readline().strip(), "104")
            keeper.stdin.close()
            keeper.stdout.close()
            keeper.wait(timeout=10)
            r = emu.run(["i2cget", "-y", "1", "0x68", "0x75"])
            self.assertEqual(r.stdout.strip(), "0x68")
            self.assertIn("malformed frame (bad magic)", emu.log_text())

    def test_a_controller_killed_mid_run_does_not_disturb_the_server(self):
        with Emulator() as emu:
            p = subprocess.Popen(emu.command([os.path.join(BIN, "i2c_loop_probe")]),
                                 stdout=subprocess.PIPE, text=True)
            self.assertEqual(p.stdout.readline().strip(), "ready")
            p.send_signal(signal.SIGKILL)
            p.wait()
            p.stdout.close()
            r = emu.run(["i2cget", "-y", "1", "0x68", "0x75"])
            self.assertEqual(r.stdout.strip(), "0x68")
            self.assertIsNone(emu.proc.poll())


if __name__ == "__main__":
    unittest.main()
