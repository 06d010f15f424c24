# SPDX-License-Identifier: MIT
"""Fault injection end to end (docs/faults.md): an unchanged libc program and i2cget see the
adapter's errno exactly in a fault's window; a timeout costs the fd's I2C_TIMEOUT in virtual time
and the run goes on; every effect is in faults.jsonl, the failed transfers in bus.pcapng and
events.jsonl; the same seed gives the same files; a fault that never took effect voids the run."""
import json
import os
import re
import subprocess
import tempfile
import unittest

import pcapng

from hil_harness import BIN, HIL, SRC, Emulator

BENCH = os.path.join(SRC, "scenarios", "md25_bench.toml")
PROBE = os.path.join(BIN, "fault_probe")


def hil(*args, timeout=120):
    return subprocess.run([HIL, "--log-level", "warn", *args], capture_output=True, text=True, timeout=timeout)


def lines_of(path):
    with open(path) as f:
        return [json.loads(l) for l in f]


class FaultRunTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-faults-")

    def tearDown(self):
        self.tmp.cleanup()

    def scenario(self, faults, duration=1.0, name="faulty", ends="by_itself"):
        """The bench rig in virtual time (fixed CPU cost: runs replay byte for byte), a one-shot
        controller, and `faults`."""
        path = os.path.join(self.tmp.name, name + ".toml")
        with open(path, "w") as f:
            f.write(f'extends = "{BENCH}"\nname = "{name}"\n[time]\nmode = "virtual"\n'
                    f'cpu_time = "fixed"\n[run]\nduration_s = {duration}\nends = "{ends}"\n'
                    + faults)
        return path

    def run_probe(self, scenario, out, *probe_args):
        r = hil("run", scenario, "--out", out, "--", PROBE, *probe_args)
        self.assertTrue(os.path.exists(os.path.join(out, "summary.json")), r.stdout + r.stderr)
        with open(os.path.join(out, "summary.json")) as f:
            return r, json.load(f)

    @staticmethod
    def reads(stdout):
        """(t_ms, result, took_ms) of each of the probe's lines."""
        return [(float(m[1]), m[2], float(m[3]))
                for m in re.finditer(r"^t=([0-9.]+) (ok 0x[0-9a-f]+|err \w+) took=([0-9.]+)$", stdout, re.M)]

    def test_an_address_nack_burst_is_eremoteio_exactly_in_its_window_and_recorded(self):
        sc = self.scenario('[[fault]]\nname = "imu-nack-burst"\ntarget = "i2c-1/0x68"\n'
                           'kind = "nack_address"\nfrom_s = 0.1\nfor_s = 0.05\n')
        out = os.path.join(self.tmp.name, "nack")
        r, summary = self.run_probe(sc, out, "0x68", "0x75", "10", "30")
        reads = self.reads(r.stdout)
        self.assertEqual(len(reads), 30, r.stdout + r.stderr)
        for t, result, _ in reads:
            want = "err EREMOTEIO" if 100.0 <= t < 150.0 else "ok 0x68"  # bcm2835: EREMOTEIO
            self.assertEqual(result, want, f"read at {t} ms")
        self.assertEqual(summary["verdict"]["result"], "PASS", summary["verdict"])
        faults = summary["faults"]
        self.assertEqual(faults["seed"], 1)  # defaulted from [run] seed, and reported
        self.assertEqual(faults["declared"][0]["applied"], 5)
        log = lines_of(os.path.join(out, "faults.jsonl"))
        # Engine time: the probe's clock started a few microseconds of call cost after engine time 0.
        self.assertEqual([round(l["t"], 3) for l in log], [0.1, 0.11, 0.12, 0.13, 0.14])
        self.assertEqual([l["seq"] for l in log], [11, 12, 13, 14, 15])  # the 11th..15th transfers
        self.assertEqual({l["effect"] for l in log}, {"address NACK (EREMOTEIO) at message 1"})
        # The failed transfers: events (each naming the fault) and pcap comments.
        nacks = [e for e in lines_of(os.path.join(out, "events.jsonl")) if e["kind"] == "i2c_nack"]
        self.assertEqual(len(nacks), 5)
        self.assertTrue(all('fault "imu-nack-burst"' in e["detail"] for e in nacks), nacks)
        comments = [r["comment"] for r in pcapng.records(os.path.join(out, "bus.pcapng")) if r["comment"]]
        self.assertEqual(sum('injected by fault "imu-nack-burst"' in c for c in comments), 5, comments[:5])

    def test_a_timeout_costs_the_fds_i2c_timeout_in_virtual_time_and_the_run_goes_on(self):
        sc = self.scenario('[[fault]]\nname = "md25-hangs"\ntarget = "i2c-1/0x58"\nkind = "timeout"\n'
                           'at_transfer = 3\n')
        out = os.path.join(self.tmp.name, "timeout")
        r, summary = self.run_probe(sc, out, "0x58", "13", "100", "6", "5")  # I2C_TIMEOUT 50 ms
        reads = self.reads(r.stdout)
        self.assertEqual(len(reads), 6, r.stdout + r.stderr)
        self.assertEqual(reads[2][1], "err ETIMEDOUT")
        self.assertAlmostEqual(reads[2][2], 50.0, delta=0.01)  # the fd's timeout, charged
        self.assertTrue(all(res.startswith("ok") for i, (_, res, _) in enumerate(reads) if i != 2), reads)
        self.assertLess(reads[0][2], 1.0)  # a good read takes its bus time
        self.assertEqual(summary["verdict"]["result"], "PASS", summary["verdict"])

    def test_a_huge_i2c_timeout_ends_at_the_runs_stop_not_hours_later(self):
        # I2C_TIMEOUT of 3e6 s: charged only up to the end of the 1 s run, where the probe is stopped.
        sc = self.scenario('[[fault]]\nname = "md25-hangs"\ntarget = "i2c-1/0x58"\nkind = "timeout"\n'
                           'at_transfer = 2\n', ends="at_duration")
        out = os.path.join(self.tmp.name, "huge")
        r, summary = self.run_probe(sc, out, "0x58", "13", "10", "1000", "300000000")
        self.assertEqual(summary["faults"]["declared"][0]["applied"], 1, summary["verdict"])
        self.assertEqual(summary["verdict"]["result"], "PASS", summary["verdict"])
        # The first read printed; the second waited until the stop signal, which ended the probe.
        self.assertEqual(len(self.reads(r.stdout)), 1, r.stdout)
        self.assertAlmostEqual(summary["files"]["trace.csv"]["until_s"], 1.0, delta=0.02)

    def test_the_same_seed_gives_the_same_files_and_a_fault_that_never_fired_voids_the_run(self):
        faults = ('[[fault]]\nname = "flaky"\ntarget = "i2c-1/0x68"\nkind = "nack_address"\n'
                  'probability = 0.3\n[[fault]]\nname = "late"\ntarget = "i2c-1"\nkind = "delay"\n'
                  'distribution = "normal"\ndelay_ms = 1\njitter_ms = 0.3\nprobability = 0.5\n')
        sc = self.scenario(faults)
        runs = []
        for i in range(2):
            out = os.path.join(self.tmp.name, f"seeded{i}")
            r, summary = self.run_probe(sc, out, "0x68", "0x75", "5", "100")
            self.assertEqual(summary["verdict"]["result"], "PASS", summary["verdict"])
            runs.append(out)
        for f in ("faults.jsonl", "trace.csv", "events.jsonl", "bus.pcapng", "scenario.toml"):
            with open(os.path.join(runs[0], f), "rb") as a, open(os.path.join(runs[1], f), "rb") as b:
                self.assertEqual(a.read(), b.read(), f)
        self.assertGreater(len(lines_of(os.path.join(runs[0], "faults.jsonl"))), 40)
        # Another seed: other draws.
        other = self.scenario(faults + "[faults]\nseed = 99\n", name="other")
        out = os.path.join(self.tmp.name, "other")
        self.run_probe(other, out, "0x68", "0x75", "5", "100")
        with open(os.path.join(runs[0], "faults.jsonl")) as a, open(os.path.join(out, "faults.jsonl")) as b:
            self.assertNotEqual(a.read(), b.read())

        # A window after the end of the run: asked for, never applied.
        late = self.scenario('[[fault]]\nname = "too-late"\ntarget = "i2c-1/0x68"\nkind = "nack_address"\n'
                             'from_s = 5\n', name="late")
        r, summary = self.run_probe(late, os.path.join(self.tmp.name, "late"), "0x68", "0x75", "10", "5")
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)  # INVALID, not FAIL, never PASS
        self.assertEqual(summary["verdict"]["result"], "INVALID")
        self.assertEqual(summary["verdict"]["how"], "fault_not_applied")
        self.assertIn('fault "too-late"', summary["verdict"]["why"])
        # ... unless it is optional.
        opt = self.scenario('[[fault]]\nname = "maybe"\ntarget = "i2c-1/0x68"\nkind = "nack_address"\n'
                            'from_s = 5\noptional = true\n', name="optional")
        r, summary = self.run_probe(opt, os.path.join(self.tmp.name, "optional"), "0x68", "0x75", "10", "5")
        self.assertEqual(summary["verdict"]["result"], "PASS", summary["verdict"])
        self.assertEqual(summary["faults"]["declared"][0]["applied"], 0)

    def test_an_unsupported_fault_fails_at_load_naming_the_key(self):
        sc = self.scenario('[[fault]]\nname = "x"\ntarget = "i2c-1/0x68"\nkind = "stuck"\n')
        r = hil("run", sc, "--out", os.path.join(self.tmp.name, "bad"), "--", PROBE, "0x68", "0x75", "10", "1")
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        self.assertRegex(r.stderr, r"faulty\.toml:\d+:\d+: key 'fault\[0\]\.kind': \"stuck\" acts on a signal")
        self.assertFalse(os.path.exists(os.path.join(self.tmp.name, "bad")))  # nothing started
        # Two faults of one name in a file that extends another: an error, not a silent merge.
        twice = self.scenario('[[fault]]\nname = "f"\ntarget = "i2c-1/0x68"\nkind = "nack_address"\n'
                              'at_transfer = 1\n[[fault]]\nname = "f"\ntarget = "i2c-1"\nkind = "delay"\n'
                              'delay_ms = 1\n', name="twice")
        r = hil("check", twice)
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        self.assertIn('name = "f" is used twice in this file', r.stderr)


class FaultToolsTest(unittest.TestCase):
    def test_i2cget_fails_the_same_way(self):
        with tempfile.TemporaryDirectory(prefix="hil-faults-") as tmp:
            path = os.path.join(tmp, "nack.toml")
            with open(path, "w") as f:
                f.write(f'extends = "{BENCH}"\n[[fault]]\nname = "imu-gone"\ntarget = "i2c-1/0x68"\n'
                        'kind = "nack_address"\noptional = true\n')
            with Emulator(scenario=path) as emu:
                r = emu.run(["i2cget", "-y", "1", "0x68", "0x75"])
                self.assertNotEqual(r.returncode, 0, r.stdout)
                self.assertIn("Error: Read failed", r.stderr)
                good = emu.run(["i2cget", "-y", "1", "0x58", "13"])  # the MD25 still answers
                self.assertEqual(good.returncode, 0, good.stderr)


if __name__ == "__main__":
    unittest.main()
