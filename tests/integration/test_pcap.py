# SPDX-License-Identifier: MIT
"""`hil serve --pcap` writes LINKTYPE_I2C_LINUX records that tshark decodes."""
import os
import shutil
import subprocess
import tempfile
import unittest

from hil_harness import Emulator


@unittest.skipUnless(shutil.which("tshark"), "tshark not installed")
class PcapTest(unittest.TestCase):
    def test_tshark_decodes_every_message(self):
        with tempfile.TemporaryDirectory() as d:
            pcap = os.path.join(d, "bus.pcapng")
            with Emulator(extra=["--pcap", pcap]) as emu:
                r = emu.run(["i2ctransfer", "-y", "1", "w1@0x68", "0x75", "r1"])
                self.assertEqual(r.stdout.strip(), "0x68")
                emu.run(["i2cset", "-y", "1", "0x58", "14", "7"])
            out = subprocess.run(["tshark", "-r", pcap, "-T", "fields", "-e", "i2c.bus", "-e", "i2c.addr",
                                  "-e", "i2c.flags", "-e", "data.data"],
                                 capture_output=True, text=True, timeout=60).stdout.split("\n")
            rows = [line.split("\t") for line in out if line]
            self.assertEqual(len(rows), 3, out)
            self.assertEqual(rows[0][:3], ["1", "0x68", "0x00000000"])
            self.assertEqual(rows[0][3], "d075")          # address byte 0xD0 (0x68 << 1), then 0x75
            self.assertEqual(rows[1][:3], ["1", "0x68", "0x00000001"])
            self.assertEqual(rows[1][3], "d168")          # read: 0xD1, WHO_AM_I = 0x68
            self.assertEqual(rows[2][1], "0x58")
            self.assertEqual(rows[2][3], "b00e07")        # MD25 reg 14 <- 7


if __name__ == "__main__":
    unittest.main()
