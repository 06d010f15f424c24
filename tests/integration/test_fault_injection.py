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

    def scenario(self, faults, duration=1.0, name="faulty", ends="by_itself", file=None):
        """The bench rig in virtual time (fixed CPU cost: runs replay byte for byte), a one-shot
        controller, and `faults`."""
        path = os.path.join(self.tmp.name, (file or name) + ".toml")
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
        # A window after an event that never comes (the probe never wakes the IMU): the same.
        never = self.scenario('[[fault]]\nname = "after-wake"\ntarget = "i2c-1/0x68"\nkind = "nack_address"\n'
                              'after_event = "wake"\n', name="never")
        r, summary = self.run_probe(never, os.path.join(self.tmp.name, "never"), "0x68", "0x75", "10", "5")
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        self.assertEqual(summary["verdict"]["how"], "fault_not_applied")
        self.assertIn('after a "wake" event, which never came', summary["verdict"]["why"])
        self.assertIsNone(summary["faults"]["declared"][0]["opened_s"])
        # ... unless it is optional.
        opt = self.scenario('[[fault]]\nname = "maybe"\ntarget = "i2c-1/0x68"\nkind = "nack_address"\n'
                            'from_s = 5\noptional = true\n', name="optional")
        r, summary = self.run_probe(opt, os.path.join(self.tmp.name, "optional"), "0x68", "0x75", "10", "5")
        self.assertEqual(summary["verdict"]["result"], "PASS", summary["verdict"])
        self.assertEqual(summary["faults"]["declared"][0]["applied"], 0)

    RANDOM_FAULTS = (
        '[[fault]]\nname = "flaky"\ntarget = "i2c-1/0x68"\nkind = "nack_address"\nprobability = 0.3\n'
        '[[fault]]\nname = "late"\ntarget = "i2c-1"\nkind = "delay"\ndistribution = "normal"\n'
        'delay_ms = 1\njitter_ms = 0.3\nprobability = 0.5\n'
        '[[fault]]\nname = "flips"\ntarget = "i2c-1/0x68"\nkind = "bitflip"\nbit_rate = 0.2\n'
        'probability = 0.5\n'
        '[[fault]]\nname = "hiss"\ntarget = "plant.imu_accel_x_mps2"\nkind = "noise"\nstddev = 0.5\n'
        'from_s = 0.2\nfor_s = 0.01\n')
    SAME = ("faults.jsonl", "trace.csv", "events.jsonl", "bus.pcapng")

    def same_files(self, a, b, names):
        for f in names:
            with open(os.path.join(a, f), "rb") as x, open(os.path.join(b, f), "rb") as y:
                self.assertEqual(x.read(), y.read(), f)

    def test_replaying_a_random_fault_log_gives_the_same_files_and_a_changed_log_voids_the_run(self):
        sc = self.scenario(self.RANDOM_FAULTS)
        first = os.path.join(self.tmp.name, "first")
        r, summary = self.run_probe(sc, first, "0x68", "0x75", "5", "100")
        self.assertEqual(summary["verdict"]["result"], "PASS", summary["verdict"])
        log_path = os.path.join(first, "faults.jsonl")
        log = lines_of(log_path)
        kinds = {l["fault"] for l in log}
        self.assertEqual(kinds, {"flaky", "late", "flips", "hiss"})  # every random kind drew
        self.assertTrue(all(len(l["bits"]) == l["value"] for l in log if l["fault"] == "flips"))
        self.assertEqual(sum(l["fault"] == "hiss" for l in log), 10)  # 10 ms of the bench's 1 ms steps

        # The log replayed on the same scenario: the same run, byte for byte.
        again = os.path.join(self.tmp.name, "again")
        r = hil("run", sc, "--out", again, "--replay-faults", log_path, "--", PROBE, "0x68", "0x75", "5", "100")
        with open(os.path.join(again, "summary.json")) as f:
            summary = json.load(f)
        self.assertEqual(summary["verdict"]["result"], "PASS", summary["verdict"])
        self.assertEqual(summary["faults"]["replay"]["matched"], len(log))
        self.assertIsNone(summary["faults"]["replay"]["diverged"])
        self.assertEqual(summary["provenance"]["overrides"]["replay_faults"], log_path)
        self.same_files(first, again, self.SAME + ("scenario.toml",))

        # The log, not the seed, decides: under another seed the replay is still the first run.
        other = self.scenario(self.RANDOM_FAULTS + "[faults]\nseed = 99\n", file="other")
        unseeded = os.path.join(self.tmp.name, "other-seed")
        self.run_probe(other, os.path.join(self.tmp.name, "other-free"), "0x68", "0x75", "5", "100")
        with open(os.path.join(self.tmp.name, "other-free", "faults.jsonl"), "rb") as f, open(log_path, "rb") as g:
            self.assertNotEqual(f.read(), g.read())  # seed 99 draws otherwise
        hil("run", other, "--out", unseeded, "--replay-faults", log_path, "--", PROBE, "0x68", "0x75", "5", "100")
        self.same_files(first, unseeded, self.SAME)

        # An edited log is applied as written: one delay taken out, the run has all the others.
        def without(name, path):
            drop = next(i for i, l in enumerate(log) if l["fault"] == name)
            with open(log_path) as f, open(path, "w") as g:
                g.writelines(l for i, l in enumerate(f) if i != drop)
            return drop
        key = lambda l: (l["seq"], l["fault"], l["effect"], l.get("value"), l.get("bits"))
        cut = os.path.join(self.tmp.name, "cut.jsonl")
        drop = without("late", cut)
        r = hil("run", sc, "--out", os.path.join(self.tmp.name, "cut"), "--replay-faults", cut, "--",
                PROBE, "0x68", "0x75", "5", "100")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertEqual([key(l) for l in lines_of(os.path.join(self.tmp.name, "cut", "faults.jsonl"))],
                         [key(l) for i, l in enumerate(log) if i != drop])
        # A noise draw taken out of its window's every-step sequence cannot be replayed: INVALID.
        hole = os.path.join(self.tmp.name, "hole.jsonl")
        without("hiss", hole)
        r = hil("run", sc, "--out", os.path.join(self.tmp.name, "hole"), "--replay-faults", hole, "--",
                PROBE, "0x68", "0x75", "5", "100")
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        with open(os.path.join(self.tmp.name, "hole", "summary.json")) as f:
            verdict = json.load(f)["verdict"]
        self.assertEqual((verdict["result"], verdict["how"]), ("INVALID", "fault_replay_diverged"))
        self.assertIn('fault "hiss" applied (t 0.2 s, seq 200, "noise"', verdict["why"])
        # The log of another controller (a read every 7 ms, not 5): the effects come at other
        # times; in virtual time that is another run, not a replay.
        r = hil("run", sc, "--out", os.path.join(self.tmp.name, "other-ctl"), "--replay-faults", log_path,
                "--", PROBE, "0x68", "0x75", "7", "100")
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        with open(os.path.join(self.tmp.name, "other-ctl", "summary.json")) as f:
            verdict = json.load(f)["verdict"]
        self.assertEqual(verdict["how"], "fault_replay_diverged")  # the headline, before the rest
        # A log read from a pipe is read once: what is checked is what is replayed.
        with open(log_path) as stdin:
            r = subprocess.run([HIL, "--log-level", "warn", "run", sc, "--out", os.path.join(self.tmp.name, "piped"),
                                "--replay-faults", "/dev/stdin", "--", PROBE, "0x68", "0x75", "5", "100"],
                               stdin=stdin, capture_output=True, text=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        with open(os.path.join(self.tmp.name, "piped", "summary.json")) as f:
            self.assertEqual(json.load(f)["faults"]["replay"]["matched"], len(log))
        self.same_files(first, os.path.join(self.tmp.name, "piped"), self.SAME)
        # A log of a longer run: its last effects never happen.
        longer = os.path.join(self.tmp.name, "longer.jsonl")
        with open(longer, "w") as g:
            with open(log_path) as f:
                g.write(f.read() + json.dumps(dict(log[-1], seq=10**9)) + "\n")
        r = hil("run", sc, "--out", os.path.join(self.tmp.name, "longer"), "--replay-faults", longer, "--",
                PROBE, "0x68", "0x75", "5", "100")
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        with open(os.path.join(self.tmp.name, "longer", "summary.json")) as f:
            verdict = json.load(f)["verdict"]
        self.assertIn("never happened in this run", verdict["why"])
        self.assertIn(f"line {len(log) + 1}", verdict["why"])

    def test_a_log_that_does_not_fit_the_scenario_fails_before_the_run_naming_file_and_line(self):
        sc = self.scenario(self.RANDOM_FAULTS)
        cases = [
            ('{"t":0,"seq":3,"fault":"flakey","effect":"x"}', 'no fault "flakey"', "did you mean"),
            ('{"t":0,"seq":3,"fault":"flaky","kind":"timeout","effect":"x"}', "key 'kind'", "another scenario"),
            ('{"t":0,"fault":"flaky","effect":"x"}', "key 'seq'", "step number"),
            ('{"t":0,"seq":3,"fault":"flips","effect":"x","bits":[-1]}', "key 'bits'", "bit numbers"),
            ("not json", "not a JSON line", ""),
            ('{"t":0,"seq":3,"fault":"late","effect":"late","value":-1}', "key 'value'", "0..60000 ms"),
            ('{"seq":3,"fault":"late","effect":"late","value":1}', "key 't'", "engine time"),
        ]
        for text, *wanted in cases:
            bad = os.path.join(self.tmp.name, "bad.jsonl")
            with open(bad, "w") as f:
                f.write('{"t":0,"seq":1,"fault":"late","effect":"late","value":1.0}\n\n' + text + "\n")
            out = os.path.join(self.tmp.name, "bad-run")
            r = hil("run", sc, "--out", out, "--replay-faults", bad, "--", PROBE, "0x68", "0x75", "5", "10")
            self.assertEqual(r.returncode, 2, text)
            self.assertIn(f"{bad}:3:", r.stderr, text)
            for w in wanted:
                self.assertIn(w, r.stderr, text)
            self.assertFalse(os.path.exists(out), "nothing is run or written")
        # A scenario without faults has nothing to replay.
        plain = self.scenario("", name="plain")
        r = hil("run", plain, "--out", out, "--replay-faults", bad, "--", PROBE, "0x68", "0x75", "5", "10")
        self.assertEqual(r.returncode, 2)
        self.assertIn("declares no [[fault]]", r.stderr)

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


class DropoutTest(unittest.TestCase):
    """An MPU-9150 dropout under the unchanged balance_pid (docs/faults.md "Kinds on a device"):
    the controller reads ACCEL..GYRO without looking at DATA_RDY, so it does not notice; every read
    succeeds and sees the last sample. At rest the robot rides out half a second of frozen IMU
    data; a whole second makes it fall, and the verdict says so."""

    ROBOT = os.path.join(SRC, "scenarios", "balance_robot.toml")

    def dropout(self, tmp, seconds):
        path = os.path.join(tmp, f"drop-{seconds}.toml")
        with open(path, "w") as f:
            f.write(f'extends = "{self.ROBOT}"\nname = "balance_robot_dropout"\n[[fault]]\n'
                    f'name = "imu-dropout"\ntarget = "imu"\nkind = "dropout"\nfrom_s = 3.0\n'
                    f'for_s = {seconds}\n')
        out = os.path.join(tmp, f"run-{seconds}")
        r = hil("run", path, "--out", out)
        with open(os.path.join(out, "summary.json")) as f:
            return r, json.load(f), out

    def test_the_reference_controller_does_not_notice_and_falls_only_after_a_long_dropout(self):
        with tempfile.TemporaryDirectory(prefix="hil-dropout-") as tmp:
            r, summary, out = self.dropout(tmp, 0.2)
            self.assertEqual(summary["verdict"]["result"], "PASS", summary["verdict"])
            # balance_pid sets the MPU to 200 Hz: 40 samples lost, one stop and one resume.
            self.assertEqual(summary["faults"]["declared"][0]["applied"], 40)
            log = lines_of(os.path.join(out, "faults.jsonl"))
            self.assertEqual([(l["effect"], l["t"]) for l in log],
                             [("samples stop", 3.001075), ("samples resume", 3.201075)])
            self.assertEqual(log[1]["seq"] - log[0]["seq"], 40)
            # It did not notice: no bus failure, no refusal, and its loop kept its period.
            kinds = {e["kind"] for e in lines_of(os.path.join(out, "events.jsonl"))}
            self.assertFalse({"i2c_nack", "i2c_timeout"} & kinds, kinds)
            self.assertEqual(summary["pacing"]["period_ms"]["p99"], 20.0, summary["pacing"])  # 50 Hz

            r, summary, _ = self.dropout(tmp, 1.0)
            self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
            self.assertEqual(summary["verdict"]["result"], "FAIL")
            self.assertIn('"fell"', summary["verdict"]["why"])


class DaqFaultTest(unittest.TestCase):
    """An AI offset at the PCI-6221's ADC under the unchanged maglev_posicast (NI-DAQmx): the
    controller regulates the voltage it reads, so with +0.5 V added at the conversion the true
    sensor voltage settles 0.5 V low (its integral action), while nothing before the window moves."""

    MAGLEV = os.path.join(SRC, "scenarios", "maglev.toml")

    @staticmethod
    def sensor(out):
        import csv
        with open(os.path.join(out, "trace.csv")) as f:
            return [(float(r["t_s"]), float(r["sensor.volts"])) for r in csv.DictReader(f)]

    def test_an_ai_offset_is_what_the_daqmx_controller_reads_and_it_moves_the_ball(self):
        with tempfile.TemporaryDirectory(prefix="hil-daqfault-") as tmp:
            path = os.path.join(tmp, "bias.toml")
            with open(path, "w") as f:
                f.write(f'extends = "{self.MAGLEV}"\nname = "maglev_ai_offset"\n[[fault]]\nname = "ai-bias"\n'
                        'target = "Dev1/ai0"\nkind = "offset"\noffset = 0.5\nfrom_s = 0.35\nfor_s = 0.25\n')
            hil("run", self.MAGLEV, "--out", os.path.join(tmp, "clean"))
            hil("run", path, "--out", os.path.join(tmp, "bias"))
            with open(os.path.join(tmp, "bias", "summary.json")) as f:
                summary = json.load(f)
            self.assertEqual(summary["faults"]["declared"][0]["applied"], 125)  # 500 Hz x 0.25 s
            clean, bias = self.sensor(os.path.join(tmp, "clean")), self.sensor(os.path.join(tmp, "bias"))
            self.assertEqual([v for t, v in clean if t < 0.35], [v for t, v in bias if t < 0.35])
            mean = lambda s: sum(v for t, v in s if 0.5 <= t < 0.6) / sum(1 for t, _ in s if 0.5 <= t < 0.6)
            self.assertAlmostEqual(mean(bias) - mean(clean), -0.5, delta=0.03)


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
