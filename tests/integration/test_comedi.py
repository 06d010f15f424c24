# SPDX-License-Identifier: MIT
"""/dev/comediN served from the emulated PCI-6221s (docs/comedi.md): Debian's unchanged comedilib
tools (comedi_board_info, comedi_test), python3-comedilib, the conformance program, a comedi and a
DAQmx program on one served board, and the comedi LQR controller holding the double pendulum in
virtual and wall time."""
import csv
import json
import os
import re
import subprocess
import tempfile
import unittest

from hil_harness import BIN, SRC, Emulator

HIL = os.path.join(BIN, "hil")
DAQ_BENCH = os.path.join(SRC, "scenarios", "daq_bench.toml")
PENDULUM = os.path.join(SRC, "scenarios", "double_pendulum_comedi.toml")

# What the kernel's ni_pcimio says about a PCI-6221 (ni_E_init; docs/references/devices.md §3.7):
# subdevice → (type line, flags, channels, max data, ranges line). Unused ones print the type only.
BOARD = {
    0: ("1 (analog input)", 0x01F1B000, 16, 65535,
        "[-10 V,10 V] [-5 V,5 V] [-1 V,1 V] [-0.2 V,0.2 V]"),
    1: ("2 (analog output)", 0x02127000, 2, 65535, "[-10 V,10 V]"),
    2: ("5 (digital I/O)", 0x10035000, 8, 1, "[0 V,5 V]"),
    3: ("0 (unused)",),
    4: ("0 (unused)",),
    5: ("9 (calibration)", 0x00040000, 1, 0, "[0,1]"),
    6: ("8 (memory)", 0x00050000, 1024, 255, "[0,1]"),
    7: ("5 (digital I/O)", 0x00070000, 16, 1, "[0,1]"),
    8: ("0 (unused)",),
    9: ("11 (serial digital I/O)", 0x00070000, 1, 255, "[0,1]"),
    10: ("5 (digital I/O)", 0x00070000, 8, 1, "[0,1]"),
    11: ("6 (counter)", 0x10039000, 3, 4294967295, "[0,1]"),
    12: ("6 (counter)", 0x10039000, 3, 4294967295, "[0,1]"),
    13: ("6 (counter)", 0x00030000, 1, 15, "[0,1]"),
}
# The command sources each streaming subdevice's driver test accepts (ni_ai_cmdtest,
# ni_ao_cmdtest, ni_cdio_cmdtest, ni_tio_cmdtest), as comedi_board_info prints them.
SOURCES = {
    0: ["start: now|ext|int", "scan_begin: timer|ext", "convert: timer|ext", "scan_end: count",
        "stop: none|count"],
    1: ["start: ext|int", "scan_begin: timer|ext", "convert: now", "scan_end: count",
        "stop: none|count"],
    2: ["start: int", "scan_begin: ext", "convert: now", "scan_end: count", "stop: none"],
    11: ["start: now|ext|int|other", "scan_begin: follow|ext|other", "convert: now|ext|other",
         "scan_end: count", "stop: none"],
}
# 1.2345 V on ±10 V: code round(1.2345 / (20 / 65536)) = 4045, straight binary 32768 + 4045.
AI0_SAMPLE = 36813


def subdevice_blocks(text):
    blocks = {}
    for m in re.finditer(r"^subdevice (\d+):\n((?:  .*\n?)*)", text, re.M):
        blocks[int(m.group(1))] = m.group(2)
    return blocks


class BoardInfoTest(unittest.TestCase):
    def test_comedi_board_info_lists_the_ni_pcimio_subdevices(self):
        with Emulator(DAQ_BENCH) as emu:
            r = emu.run(["comedi_board_info", "/dev/comedi0"], timeout=60)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            out = r.stdout
            self.assertIn("  version code: 0x00074c\n", out)
            self.assertIn("  driver name: ni_pcimio\n", out)
            self.assertIn("  board name: pci-6221\n", out)
            self.assertIn("  number of subdevices: 14\n", out)
            blocks = subdevice_blocks(out)
            self.assertEqual(sorted(blocks), list(range(14)))
            for n, want in BOARD.items():
                block = blocks[n]
                self.assertIn("  type: %s\n" % want[0], block, n)
                if len(want) == 1:
                    self.assertNotIn("flags", block)
                    continue
                self.assertIn("  flags: 0x%08x\n" % want[1], block, n)
                self.assertIn("  number of channels: %d\n" % want[2], block, n)
                self.assertIn("  max data value: %d\n" % want[3], block, n)
                self.assertIn("    all chans: %s\n" % want[4], block, n)
                for line in SOURCES.get(n, ["not supported"]):
                    self.assertIn("    %s\n" % line, block, (n, block))
            # The generic timed AI command comedilib fills: 1 channel at the board's 4 µs.
            self.assertIn("    scan_begin: timer 4000\n    convert: timer 4000\n", blocks[0])
            # Nothing was refused while listing (a probe of a listed feature says so on stderr).
            self.assertNotIn("not emulated", r.stderr)
            # The second board is /dev/comedi1; a third does not exist.
            r = emu.run(["comedi_board_info", "/dev/comedi1"], timeout=60)
            self.assertEqual(r.returncode, 0, r.stderr)
            r = emu.run(["comedi_board_info", "/dev/comedi2"], timeout=60)
            self.assertNotEqual(r.returncode, 0)
            self.assertIn("/dev/comedi2 is not a DAQ board of the rig (ENOENT); the rig declares "
                          "/dev/comedi0 (Dev1), /dev/comedi1 (Dev2)", r.stderr)


class ConformanceTest(unittest.TestCase):
    def test_conformance_program(self):
        with Emulator(DAQ_BENCH) as emu:
            r = emu.run([os.path.join(BIN, "comedi_conformance")], timeout=120)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            m = re.search(r"comedi_conformance: (\d+) checks, 0 failed", r.stdout)
            self.assertIsNotNone(m, r.stdout)
            self.assertGreaterEqual(int(m.group(1)), 150)

    def test_a_program_polling_without_sleeping_gets_its_scans_in_both_time_modes(self):
        # Non-blocking reads in a tight loop: in virtual time each read is a bridge call, so the
        # program's clock moves as a spinning program's does and the 50 scans come in 0.5 s.
        for mode in ("virtual", "wall"):
            with tempfile.TemporaryDirectory(prefix="hil-comedi-") as tmp:
                r = subprocess.run([HIL, "run", DAQ_BENCH, "--time", mode, "--set", 'run.ends="by_itself"',
                                    "--out", os.path.join(tmp, "run"), "--",
                                    os.path.join(BIN, "comedi_conformance"), "--nonblocking-poll"],
                                   capture_output=True, text=True, timeout=120)
            self.assertEqual(r.returncode, 0, mode + ": " + r.stdout + r.stderr)
            self.assertIn("comedi_conformance --nonblocking-poll: 2 checks, 0 failed", r.stdout, mode)

    def test_comedilib_test_suite_on_ai_ao_dio(self):
        # comedi_test: comedilib's own tests of a device (info, instructions, commands, mmap,
        # select, buffer configuration), unchanged.
        with Emulator(DAQ_BENCH) as emu:
            for subdevice in (0, 1, 2):
                r = emu.run(["comedi_test", "-f", "/dev/comedi0", "-s", str(subdevice)], timeout=120)
                self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
                bad = [l for l in r.stdout.splitlines() if l.startswith(("E:", "W:"))]
                if subdevice == 1:
                    # The AO command is listed and its test answered as the driver does; starting
                    # it is refused (docs/comedi.md: only AI commands stream).
                    self.assertIn("comedi_command: Operation not supported", r.stdout + r.stderr)
                self.assertEqual(bad, [], r.stdout)
                self.assertIn("got EPERM, good", r.stdout)
                if subdevice == 0:
                    self.assertIn("compare ok", r.stdout)  # mmap = read()
                    self.assertIn("command_test returned 1, good", r.stdout)

    def test_python3_comedilib_reads_a_channel(self):
        with Emulator(DAQ_BENCH) as emu:
            r = emu.python(
                "import comedi.comedi as c  # (Debian: the module is comedi/comedi.py)\n"
                "d = c.comedi_open('/dev/comedi0')\n"
                "assert d is not None\n"
                "rc, v = c.comedi_data_read(d, 0, 0, 0, c.AREF_GROUND)\n"
                "rng = c.comedi_get_range(d, 0, 0, 0)\n"
                "print(rc, v, c.comedi_get_board_name(d), round(c.comedi_to_phys(v, rng, 65535), 4))\n")
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            self.assertEqual(r.stdout.split(), ["1", str(AI0_SAMPLE), "pci-6221", "1.2346"])


class SameBoardTest(unittest.TestCase):
    def test_a_comedi_and_a_daqmx_program_see_the_same_values(self):
        daqmx = (
            "import ctypes, ctypes.util\n"
            "lib = ctypes.CDLL(ctypes.util.find_library('nidaqmx'))\n"
            "t = ctypes.c_void_p()\n"
            "assert lib.DAQmxCreateTask(b'ao', ctypes.byref(t)) == 0\n"
            "assert lib.DAQmxCreateAOVoltageChan(t, b'Dev1/ao0', b'', ctypes.c_double(-10),"
            " ctypes.c_double(10), 10348, None) == 0\n"
            "assert lib.DAQmxWriteAnalogScalarF64(t, 1, ctypes.c_double(1), ctypes.c_double(-3.0),"
            " None) == 0\n"
            "a = ctypes.c_void_p()\n"
            "assert lib.DAQmxCreateTask(b'ai', ctypes.byref(a)) == 0\n"
            "assert lib.DAQmxCreateAIVoltageChan(a, b'Dev1/ai0', b'', 10083, ctypes.c_double(-10),"
            " ctypes.c_double(10), 10348, None) == 0\n"
            "v = ctypes.c_double()\n"
            "assert lib.DAQmxReadAnalogScalarF64(a, ctypes.c_double(1), ctypes.byref(v), None) == 0\n"
            "print(repr(v.value))\n")
        comedi = (
            "import time\nimport comedi.comedi as c\n"
            "d = c.comedi_open('/dev/comedi0')\n"
            "time.sleep(0.01)\n"
            "print(c.comedi_data_read(d, 0, 0, 0, c.AREF_GROUND)[1],"
            " c.comedi_data_read(d, 0, 1, 0, c.AREF_GROUND)[1],"
            " c.comedi_data_read(d, 1, 0, 0, c.AREF_GROUND)[1])\n")
        with Emulator(DAQ_BENCH) as emu:
            r = emu.python(daqmx)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            daqmx_ai0 = float(r.stdout.strip())
            r = emu.python(comedi)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            ai0, ai1, ao0 = (int(x) for x in r.stdout.split())
        lsb = 20.0 / 65536
        # ai0: the same converter code through both stacks.
        self.assertEqual(ai0 - 32768, round(daqmx_ai0 / lsb))
        self.assertEqual(ai0, AI0_SAMPLE)
        # DAQmx wrote −3 V to ao0: comedi reads its code back, and the loopback ai1 shows it.
        self.assertEqual(ao0 - 32768, round(-3.0 / lsb))
        self.assertEqual(ai1, ao0)


class PendulumTest(unittest.TestCase):
    def run_pendulum(self, extra, command=()):
        with tempfile.TemporaryDirectory(prefix="hil-dpc-") as tmp:
            out = os.path.join(tmp, "run")
            argv = [HIL, "run", PENDULUM, "--out", out] + list(extra)
            if command:
                argv += ["--"] + list(command)
            r = subprocess.run(argv, capture_output=True, text=True, timeout=120)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            with open(os.path.join(out, "summary.json")) as f:
                summary = json.load(f)
            with open(os.path.join(out, "trace.csv")) as f:
                rows = list(csv.DictReader(f))
        self.assertEqual(len(summary["assertions"]), 4)
        self.assertTrue(all(a["passed"] for a in summary["assertions"]), summary["assertions"])
        # The controller really drove the cart from θ1 = 0.1 rad (not a plant left at rest).
        self.assertEqual(float(rows[0]["x.theta1_rad"]), 0.1)
        self.assertGreater(max(abs(float(x["u.v"])) for x in rows), 1.0)
        last = [x for x in rows if float(x["t_s"]) >= 15.0]
        self.assertLess(max(abs(float(x["x.theta1_rad"])) for x in last), 0.02)
        # 20 s at 200 Hz: all 4000 periods in virtual time; in wall time the end's SIGINT may
        # come a period early.
        m = re.search(r"double_pendulum_lqr_comedi: (\d+) periods at 200 Hz", r.stdout + r.stderr)
        self.assertIsNotNone(m, r.stdout + r.stderr)
        self.assertGreaterEqual(int(m.group(1)), 4000 if "wall" not in extra else 3990)
        return r

    def test_holds_the_rig_in_virtual_time(self):
        self.run_pendulum([])

    def test_holds_the_rig_paced_by_a_streamed_acquisition(self):
        self.run_pendulum([], ["double_pendulum_lqr_comedi", "--duration", "20", "--clock", "ai"])

    def test_holds_the_rig_in_wall_time(self):
        self.run_pendulum(["--time", "wall"])

    def test_a_controller_that_cannot_reach_its_boards_fails_the_run(self):
        # The false-PASS question: on a rig with one DAQ board (the maglev's Dev1) there is no
        # /dev/comedi1; the controller stops at once and the run must not pass.
        with tempfile.TemporaryDirectory(prefix="hil-dpc-") as tmp:
            r = subprocess.run([HIL, "run", os.path.join(SRC, "scenarios", "maglev.toml"), "--out",
                                os.path.join(tmp, "run"), "--", "double_pendulum_lqr_comedi",
                                "--duration", "2"], capture_output=True, text=True, timeout=120)
            self.assertNotEqual(r.returncode, 0, r.stdout + r.stderr)
            self.assertNotIn("result: PASS", r.stdout)
            self.assertIn("/dev/comedi1 is not a DAQ board of the rig (ENOENT)", r.stdout + r.stderr)

if __name__ == "__main__":
    unittest.main()
