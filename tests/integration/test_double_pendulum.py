# SPDX-License-Identifier: MIT
"""End to end: `hil run scenarios/double_pendulum.toml` with the unchanged double_pendulum_lqr
binary (two PCI-6221 boards through the drop-in NI-DAQmx library) passes its assertions."""
import csv
import json
import os
import subprocess
import tempfile
import unittest

from hil_harness import BIN, SRC

HIL = os.path.join(BIN, "hil")


class DoublePendulumTest(unittest.TestCase):
    def test_lqr_holds_both_rods_from_a_tenth_of_a_radian(self):
        with tempfile.TemporaryDirectory(prefix="hil-dp-") as tmp:
            out = os.path.join(tmp, "run")
            r = subprocess.run([HIL, "run", os.path.join(SRC, "scenarios", "double_pendulum.toml"), "--out", out],
                               capture_output=True, text=True, timeout=120)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            with open(os.path.join(out, "summary.json")) as f:
                summary = json.load(f)
            self.assertTrue(all(a["passed"] for a in summary["assertions"]), summary["assertions"])
            with open(os.path.join(out, "trace.csv")) as f:
                rows = list(csv.DictReader(f))
            # The controller really drove the cart (not a plant left alone at rest).
            self.assertEqual(float(rows[0]["x.theta1_rad"]), 0.1)
            self.assertGreater(max(abs(float(x["u.v"])) for x in rows), 1.0)
            last = [x for x in rows if float(x["t_s"]) >= 15.0]
            self.assertLess(max(abs(float(x["x.theta1_rad"])) for x in last), 0.02)
            self.assertIn("double_pendulum_lqr:", r.stdout + r.stderr)


if __name__ == "__main__":
    unittest.main()
