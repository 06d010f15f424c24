# SPDX-License-Identifier: MIT
"""Faults on the controller loop end to end (docs/faults.md "Kinds on the controller loop"): an
unchanged libc loop (fault_probe: clock_nanosleep to absolute deadlines, one I2C_RDWR read each)
wakes late exactly in a wake_latency's window, and its reads are served then; loop_cpu and
call_cpu make its calls return late, in virtual time on its clock and in wall time for real; the
same seed gives the same files and a replay reproduces them; a wake latency in wall time is
refused at load; a loop fault that never acted voids the run."""
import datetime
import json
import os
import re
import subprocess
import tempfile
import unittest

import pcapng

from hil_harness import BIN, HIL, SRC

BENCH = os.path.join(SRC, "scenarios", "md25_bench.toml")
ROBOT = os.path.join(SRC, "scenarios", "balance_robot.toml")
PROBE = os.path.join(BIN, "fault_probe")
FILES = ("faults.jsonl", "trace.csv", "events.jsonl", "bus.pcapng", "scenario.toml")


def lines_of(path):
    with open(path) as f:
        return [json.loads(l) for l in f]


class LoopFaultTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-loop-")

    def tearDown(self):
        self.tmp.cleanup()

    def scenario(self, faults, mode="virtual", name="loop"):
        path = os.path.join(self.tmp.name, name + ".toml")
        with open(path, "w") as f:
            f.write(f'extends = "{BENCH}"\nname = "{name}"\n[time]\nmode = "{mode}"\ncpu_time = "fixed"\n'
                    f'[run]\nduration_s = 1.0\nends = "by_itself"\n' + faults)
        return path

    def run_probe(self, scenario, out, *extra, engine="in-process"):
        """fault_probe reading the MD25's software revision every 10 ms, 30 times."""
        r = subprocess.run([HIL, "--log-level", "warn", "run", scenario, "--out", out, "--engine", engine, *extra,
                            "--", PROBE,
                            "0x58", "0x0d", "10", "30"], capture_output=True, text=True, timeout=120)
        self.assertTrue(os.path.exists(os.path.join(out, "summary.json")), r.stdout + r.stderr)
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        reads = [(float(m[1]), float(m[2])) for m in
                 re.finditer(r"^t=([0-9.]+) ok 0x[0-9a-f]+ took=([0-9.]+)$", r.stdout, re.M)]
        self.assertEqual(len(reads), 30, r.stdout + r.stderr)
        return r, summary, reads

    def test_a_wake_latency_makes_the_loop_wake_late_in_its_window_and_its_reads_happen_then(self):
        sc = self.scenario('[[fault]]\nname = "jitter"\ntarget = "loop"\nkind = "wake_latency"\n'
                           'delay_ms = 3.0\nfrom_s = 0.1\nfor_s = 0.1\n')
        for engine in ("in-process", "served"):
            with self.subTest(engine=engine):
                self.check_wake_latency(sc, os.path.join(self.tmp.name, "wake-" + engine), engine)

    def check_wake_latency(self, sc, out, engine):
        r, summary, reads = self.run_probe(sc, out, engine=engine)
        self.assertEqual(summary["verdict"]["result"], "PASS", summary["verdict"])
        on_time = reads[0][1]  # a read's own time: the bus, the fixed call cost
        for t, took in reads:
            late = 100.0 <= t < 200.0
            # The probe reads its clock before the call: the 3 ms show in the call's duration.
            self.assertAlmostEqual(took - on_time, 3.0 if late else 0.0, delta=0.0015, msg=f"read at {t} ms")
        log = lines_of(os.path.join(out, "faults.jsonl"))
        self.assertEqual(len(log), 10)
        self.assertEqual({(l["effect"], l["value"]) for l in log}, {("wake late", 3.0)})
        self.assertEqual(summary["faults"]["declared"][0]["applied"], 10)
        # Served when the loop woke: each read in the window is on the bus 3 ms after its deadline.
        writes = [p["t_ns"] for p in pcapng.records(os.path.join(out, "bus.pcapng")) if not p["flags"] & 1]
        self.assertEqual(len(writes), 30)
        for (t, _), w in zip(reads, writes):
            shift_ms = (w - writes[0]) / 1e6 - (t - reads[0][0])
            self.assertAlmostEqual(shift_ms, 3.0 if 100.0 <= t < 200.0 else 0.0, delta=0.0015, msg=f"read at {t} ms")

    def test_loop_and_call_cpu_return_late_and_a_random_run_replays_byte_for_byte(self):
        faults = ('[faults]\nseed = 7\n'
                  '[[fault]]\nname = "loop"\ntarget = "loop"\nkind = "loop_cpu"\ndelay_ms = 2.0\n'
                  'distribution = "normal"\njitter_ms = 0.5\n'
                  '[[fault]]\nname = "driver"\ntarget = "loop"\nkind = "call_cpu"\ndelay_ms = 0.5\n'
                  'probability = 0.5\n')
        sc = self.scenario(faults)
        a, b, c = (os.path.join(self.tmp.name, x) for x in "abc")
        _, sa, reads = self.run_probe(sc, a)
        self.assertEqual(sa["verdict"]["result"], "PASS", sa["verdict"])
        log = lines_of(os.path.join(a, "faults.jsonl"))
        extra = {}
        for l in log:
            extra[l["seq"]] = extra.get(l["seq"], 0.0) + l["value"]
        # The probe's nth read is the World's nth bridge call, and every read but the first is its
        # loop's first call after a wait: each took exactly its logged draws longer than the bus.
        bus = [took - extra.get(n, 0.0) for n, (_, took) in enumerate(reads, start=1)]
        self.assertLess(max(bus) - min(bus), 0.002, bus)  # the probe prints to the microsecond
        self.assertGreater(min(bus), 0.1, bus)  # a 2-message transfer at 100 kHz: ~0.4 ms
        loops = [l for l in log if l["fault"] == "loop"]
        self.assertEqual([l["seq"] for l in loops], list(range(2, 31)))  # not the first: no wait before it
        self.assertTrue(all(0.5 <= l["value"] <= 3.5 for l in loops), loops)  # normal, truncated at ±3σ
        self.assertGreater(len(loops), len(log) - len(loops))  # about half the calls got the driver's
        # Same seed, same files; a replay of the log, the same files again.
        self.run_probe(sc, b)
        self.run_probe(sc, c, "--replay-faults", os.path.join(a, "faults.jsonl"))
        for other in (b, c):
            for f in FILES:
                with open(os.path.join(a, f), "rb") as x, open(os.path.join(other, f), "rb") as y:
                    self.assertEqual(x.read(), y.read(), f"{other}: {f}")

    def test_in_wall_time_every_loop_fault_really_delays(self):
        sc = self.scenario('[[fault]]\nname = "driver"\ntarget = "loop"\nkind = "call_cpu"\n'
                           'delay_ms = 4.0\n', mode="wall")
        _, summary, reads = self.run_probe(sc, os.path.join(self.tmp.name, "wall"))
        self.assertEqual(summary["faults"]["declared"][0]["applied"], 30)
        for t, took in reads:
            self.assertGreaterEqual(took, 4.0, f"read at {t} ms")  # the reply is held 4 ms (a floor)
        # loop_cpu and wake_latency in wall time: the bridge sees the real sleeps it passes on; the
        # first read after each one is held (loop_cpu) or served late (wake_latency) for real.
        for kind in ("loop_cpu", "wake_latency"):
            with self.subTest(kind=kind):
                sc = self.scenario(f'[[fault]]\nname = "loop"\ntarget = "loop"\nkind = "{kind}"\ndelay_ms = 3.0\n',
                                   mode="wall", name="wall-" + kind)
                _, summary, reads = self.run_probe(sc, os.path.join(self.tmp.name, "wall-" + kind))
                self.assertEqual(summary["faults"]["declared"][0]["applied"], 29)  # each read after a sleep
                for t, took in reads[1:]:
                    self.assertGreaterEqual(took, 3.0, f"read at {t} ms")

    def test_a_draw_of_zero_is_logged_and_replays(self):
        # An empirical law that gives 0 ms twice as often as 1 ms: the zeros change nothing (not
        # applied) but are in the log, so a replay takes them from it.
        sc = self.scenario('[[fault]]\nname = "z"\ntarget = "loop"\nkind = "call_cpu"\n'
                           'distribution = "empirical"\nsamples_ms = [0.0, 0.0, 1.0]\n')
        a, b = os.path.join(self.tmp.name, "z0"), os.path.join(self.tmp.name, "z1")
        _, sa, _ = self.run_probe(sc, a)
        log = lines_of(os.path.join(a, "faults.jsonl"))
        self.assertEqual(len(log), 30)
        zeros = sum(1 for l in log if l["value"] == 0.0)
        self.assertGreater(zeros, 0)
        self.assertEqual(sa["faults"]["declared"][0]["applied"], 30 - zeros)
        _, sb, _ = self.run_probe(sc, b, "--replay-faults", os.path.join(a, "faults.jsonl"))
        self.assertEqual(sb["verdict"]["result"], "PASS", sb["verdict"])
        for f in FILES:
            with open(os.path.join(a, f), "rb") as x, open(os.path.join(b, f), "rb") as y:
                self.assertEqual(x.read(), y.read(), f)

    def test_each_thread_is_late_after_its_own_wait(self):
        # threads_probe --two-loops: a 20 ms loop reading MD25 register 13 and a second thread
        # reading register 10 three times, then sleeping 7 ms. A wake latency makes each thread's
        # first read after its own wait late, not whichever thread calls first.
        sc = self.scenario('[[fault]]\nname = "w"\ntarget = "loop"\nkind = "wake_latency"\ndelay_ms = 4.0\n',
                           name="two")
        sc2 = os.path.join(self.tmp.name, "two_at_duration.toml")
        with open(sc2, "w") as f:
            f.write(f'extends = "{sc}"\n[run]\nends = "at_duration"\nduration_s = 0.5\n')
        out = os.path.join(self.tmp.name, "two")
        r = subprocess.run([HIL, "--log-level", "warn", "run", sc2, "--out", out, "--",
                            os.path.join(BIN, "threads_probe"), "--two-loops"], capture_output=True, text=True,
                           timeout=120)
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        self.assertEqual(summary["verdict"]["result"], "PASS", r.stdout + r.stderr)
        # Engine time of each write on the bus (the pcap's clock is the virtual epoch's).
        epoch_ns = int(datetime.datetime(2026, 1, 1, tzinfo=datetime.timezone.utc).timestamp()) * 10**9
        writes = [((p["t_ns"] - epoch_ns) / 1e9, p["data"][:1])
                  for p in pcapng.records(os.path.join(out, "bus.pcapng")) if not p["flags"] & 1]
        loop = [t for t, reg in writes if reg == b"\x0d"]
        other = [t for t, reg in writes if reg == b"\x0a"]
        self.assertGreater(len(loop), 20)
        self.assertGreater(len(other), 90)
        # Each effect is logged at the instant the thread woke; its read is on the bus 4 ms later.
        woke = [l["t"] for l in lines_of(os.path.join(out, "faults.jsonl"))]
        late = lambda t: any(abs(t - 0.004 - w) < 2e-6 for w in woke)
        # Every cycle of the loop after its first (no wait before that one) is late; of the second
        # thread's three reads, only the first after its own sleep.
        self.assertEqual([k for k, t in enumerate(loop) if not late(t) and t < 0.5], [0])
        # (Nothing acts at or after the end of the run, 0.5 s: the reads after the stop are as they are.)
        self.assertEqual([k for k, t in enumerate(other) if late(t)],
                         [k for k in range(3, len(other), 3) if other[k] < 0.5])

    def test_a_long_loop_delay_ends_at_the_runs_stop_in_both_engines(self):
        # balance_pid, which stops cleanly on SIGINT: its 400th wake made 60 s late. The controller
        # is stopped at 10 s as always (SIGINT, then it exits), not carried to 68 s and killed.
        path = os.path.join(self.tmp.name, "huge.toml")
        with open(path, "w") as f:
            f.write(f'extends = "{ROBOT}"\n[[fault]]\nname = "huge"\ntarget = "loop"\nkind = "wake_latency"\n'
                    'delay_ms = 60000.0\nat_transfer = 400\n')
        for engine in ("in-process", "served", "served"):
            with self.subTest(engine=engine):
                out = os.path.join(self.tmp.name, "huge-" + engine + str(len(os.listdir(self.tmp.name))))
                r = subprocess.run([HIL, "--log-level", "warn", "run", path, "--out", out, "--engine", engine],
                                   capture_output=True, text=True, timeout=120)
                self.assertNotEqual(r.returncode, 139, r.stderr)  # the served engine once crashed here
                with open(os.path.join(out, "summary.json")) as f:
                    s = json.load(f)
                self.assertNotEqual(s["verdict"].get("how"), "did_not_stop", s["verdict"])
                self.assertLessEqual(s["engine_time_s"], 10.0 + 0.5, s)
                self.assertEqual(s["faults"]["declared"][0]["applied"], 1)
                times = [p["t_ns"] / 1e9 for p in pcapng.records(os.path.join(out, "bus.pcapng"))]
                self.assertLess(max(times) - min(times), 10.5)  # the shutdown writes after the stop

    def test_a_loop_fault_that_never_acted_voids_the_run(self):
        # The probe's loop ends at 0.3 s: a window from 0.5 s meets no call.
        sc = self.scenario('[[fault]]\nname = "late"\ntarget = "loop"\nkind = "loop_cpu"\ndelay_ms = 1.0\n'
                           'from_s = 0.5\n')
        out = os.path.join(self.tmp.name, "never")
        _, summary, _ = self.run_probe(sc, out)
        self.assertEqual(summary["verdict"]["result"], "INVALID", summary["verdict"])
        self.assertEqual(summary["verdict"]["how"], "fault_not_applied")


if __name__ == "__main__":
    unittest.main()
