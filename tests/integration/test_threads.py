# SPDX-License-Identifier: MIT
"""Threads in virtual time (docs/virtual-time.md "Threads"): a controller with a telemetry thread
(sleeps, prints, timed condition wait) and one on the C++ standard library run deterministically
— byte-identical run files and output, 20 runs out of 20, in-process and served alike — and what
cannot be scheduled (a semaphore, a deadlock) is refused with the same message every time."""
import hashlib
import json
import os
import re
import subprocess
import tempfile
import unittest

from hil_harness import BIN, HIL

PROBE = os.path.join(os.path.dirname(__file__), "scenarios", "probe.toml")
RUNS = 20


def run(out, *argv, engine="in-process"):
    r = subprocess.run([HIL, "--log-level", "warn", "run", PROBE, "--out", out, "--engine", engine, "--",
                        *argv], capture_output=True, text=True, timeout=120)
    with open(os.path.join(out, "summary.json")) as f:
        return r, json.load(f)


def fingerprint(out, stdout):
    h = {}
    for name in ("trace.csv", "bus.pcapng", "events.jsonl"):
        with open(os.path.join(out, name), "rb") as f:
            h[name] = hashlib.sha256(f.read()).hexdigest()
    # The program's own output, without hil run's lines about wall time and the directory.
    h["stdout"] = hashlib.sha256("\n".join(l for l in stdout.splitlines() if l.startswith(("telemetry", "worker",
                                                                                              "threads"))).encode()).hexdigest()
    return h


class ThreadsTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="hil-threads-")

    def tearDown(self):
        self.tmp.cleanup()

    def repeat(self, *argv):
        prints = set()
        for i in range(RUNS):
            out = os.path.join(self.tmp.name, f"{argv[0].split('/')[-1]}-{i}")
            r, s = run(out, *argv)
            self.assertEqual(s["verdict"]["result"], "PASS", r.stdout + r.stderr)
            prints.add(json.dumps(fingerprint(out, r.stdout), sort_keys=True))
        self.assertEqual(len(prints), 1, "runs differ")
        return r

    def test_a_telemetry_thread_runs_deterministically(self):
        r = self.repeat(os.path.join(BIN, "threads_probe"), "--telemetry")
        lines = [l for l in r.stdout.splitlines() if l.startswith("telemetry")]
        # 250 control cycles of 20 ms in 5 s; the telemetry thread is woken by the loop every 5th
        # cycle or by its 50 ms timeout, then sleeps 30 ms: its first wait times out at t = 50 ms
        # (plus the bridge calls' fixed cost), after the cycles at 0, 20 and 40 ms.
        self.assertRegex(r.stdout, r"threads_probe: 250 cycles, telemetry woke \d+ times signalled and \d+ by timeout")
        first = re.match(r"telemetry t=(\d+\.\d+) cycles=(\d+) (\w+)", lines[0])
        self.assertAlmostEqual(float(first.group(1)) - 100.0, 0.050, delta=0.001)  # CLOCK_MONOTONIC starts at 100 s
        self.assertEqual((first.group(2), first.group(3)), ("3", "timeout"))
        times = [float(re.match(r"telemetry t=(\d+\.\d+)", l).group(1)) for l in lines]
        self.assertEqual(times, sorted(times))

    def test_a_helper_thread_that_reads_the_clock_first_and_waits_in_poll_and_select(self):
        # The clock belongs to no thread: a helper that reads it before the control thread has
        # opened a device takes nothing from it (once, the control thread was then refused).
        # Its poll() and select() timeouts are virtual waits: exact, and the same 20 times.
        r = self.repeat(os.path.join(BIN, "threads_probe"), "--poll")
        self.assertRegex(r.stdout, r"threads_probe: 250 cycles with a poll/select thread")
        waits = [re.match(r"worker (poll|select) t=(\d+\.\d+) waited (\d+\.\d+)", l).groups()
                 for l in r.stdout.splitlines() if l.startswith("worker ")]
        self.assertGreater(len(waits), 150)  # 5 s of alternating 15 ms and 25 ms waits
        for kind, _, waited in waits[:-1]:
            want = 0.015 if kind == "poll" else 0.025
            self.assertGreaterEqual(float(waited), want)
            self.assertLess(float(waited), want + 0.001, (kind, waited))  # + the calls' fixed cost
        self.assertEqual([k for k, _, _ in waits[:4]], ["poll", "select", "poll", "select"])

    def test_the_cpp_standard_library_runs_deterministically(self):
        r = self.repeat(os.path.join(BIN, "threads_cpp_probe"))
        self.assertRegex(r.stdout, r"threads_cpp_probe: 167 units of work")

    def test_the_served_engine_gives_the_same_files_as_the_in_process_one(self):
        argv = (os.path.join(BIN, "threads_probe"), "--telemetry")
        a, b = os.path.join(self.tmp.name, "in"), os.path.join(self.tmp.name, "served")
        ra, _ = run(a, *argv)
        rb, sb = run(b, *argv, engine="served")
        self.assertEqual(sb["verdict"]["result"], "PASS", rb.stdout + rb.stderr)
        self.assertEqual(fingerprint(a, ra.stdout), fingerprint(b, rb.stdout))

    def refused_20_times(self, *argv):
        messages = set()
        for i in range(RUNS):
            r, s = run(os.path.join(self.tmp.name, f"refused-{argv[-1]}-{i}"), *argv)
            self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
            self.assertEqual(s["verdict"]["result"], "INVALID")
            self.assertEqual(s["verdict"]["how"], "refused")
            messages.add(s["bridge"]["refused"])
        self.assertEqual(len(messages), 1, messages)
        self.last_stdout = r.stdout
        return messages.pop()

    def test_a_join_waits_for_its_own_thread_when_libc_reuses_the_handle(self):
        r, s = run(os.path.join(self.tmp.name, "reuse"), os.path.join(BIN, "threads_probe"), "--reuse")
        self.assertEqual(s["verdict"]["result"], "PASS", r.stdout + r.stderr)
        m = re.search(r"8 workers joined, (\d+) handle\(s\) reused, in ([\d.]+) s", r.stdout)
        self.assertIsNotNone(m, r.stdout)
        self.assertGreater(int(m.group(1)), 0, "libc did not reuse a handle: the case is not exercised")
        self.assertGreaterEqual(float(m.group(2)), 0.08)  # 8 sleeps of 10 ms, one after another
        self.assertLess(float(m.group(2)), 0.09)

    def test_a_thread_blocked_on_real_io_is_named_not_refused(self):
        r, s = run(os.path.join(self.tmp.name, "pipe"), os.path.join(BIN, "threads_probe"), "--pipe")
        self.assertEqual(s["verdict"]["result"], "PASS", r.stdout + r.stderr)
        self.assertIn('the reader got "data"', r.stdout)
        notes = [n for n in s["bridge"]["notes"] if "on real I/O" in n]
        self.assertEqual(len(notes), 1, s["bridge"]["notes"])
        self.assertIn("thread 2 (threads_probe) blocks in read on real I/O (pipe)", notes[0])

    def test_a_semaphore_wait_is_refused_with_the_same_message_every_time(self):
        m = self.refused_20_times(os.path.join(BIN, "threads_probe"), "--semaphore")
        self.assertIn("thread 2 (threads_probe) is blocked in a futex wait (sem_wait", m)
        self.assertIn("thread 1 (threads_probe) ready to run", m)  # thread 2 started at its next bridge call

    def test_a_deadlock_is_refused_with_the_same_message_every_time(self):
        m = self.refused_20_times(os.path.join(BIN, "threads_probe"), "--deadlock")
        self.assertIn("two threads about to wait for each other", self.last_stdout)  # flushed before the stop
        self.assertIn("a deadlock: every thread waits with no timeout", m)
        self.assertIn("thread 1 (threads_probe) in pthread_cond_wait; thread 2 (threads_probe) in pthread_cond_wait", m)

    def test_a_refusal_is_the_same_with_the_served_engine(self):
        # The bridge refuses in the controller's process whichever engine serves it; the served
        # run's verdict says so in the same words.
        argv = (os.path.join(BIN, "threads_probe"), "--semaphore")
        verdicts = {}
        for engine in ("in-process", "served"):
            r, s = run(os.path.join(self.tmp.name, "refused-" + engine), *argv, engine=engine)
            self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
            verdicts[engine] = (s["verdict"]["result"], s["verdict"]["how"], s["bridge"]["refused"])
        self.assertEqual(verdicts["served"][:2], ("INVALID", "refused"))
        self.assertEqual(verdicts["served"], verdicts["in-process"])


if __name__ == "__main__":
    unittest.main()
