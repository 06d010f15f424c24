# SPDX-License-Identifier: MIT
"""The drop-in NI-DAQmx library against `hil serve scenarios/daq_bench.toml`: the C conformance
program, a Python client through ctypes.util.find_library, a missing and a vanished emulator."""
import ctypes
import json
import os
import signal
import subprocess
import unittest

from hil_harness import BIN, SRC, Emulator

DAQ_BENCH = os.path.join(SRC, "scenarios", "daq_bench.toml")
LIB_DIR = os.path.join(BIN, "..", "lib")

CTYPES_CLIENT = r"""
import ctypes, ctypes.util, sys
name = ctypes.util.find_library('nidaqmx')
print('found', name)
lib = ctypes.CDLL(name)
need = lib.DAQmxGetSysDevNames(None, 0)
buf = ctypes.create_string_buffer(need)
status = lib.DAQmxGetSysDevNames(buf, need)
print('status', status, 'devices', buf.value.decode())
category = ctypes.c_int32()
lib.DAQmxGetDevProductCategory(b'Dev2', ctypes.byref(category))
kind = ctypes.create_string_buffer(64)
lib.DAQmxGetDevProductType(b'Dev2', kind, 64)
print('Dev2', kind.value.decode(), category.value)
"""


class DaqmxTest(unittest.TestCase):
    def test_c_conformance_program_passes_every_check(self):
        # In virtual time (`hil serve --time virtual`): the program's sample clocks, timeouts and
        # late-sample checks run on the engine's clock, so they are exact and not at the mercy
        # of a shared CI machine. The program's computing between calls costs a fixed time (not
        # its measured CPU time, which a loaded machine inflates: 0.0999 s once in CI).
        with Emulator(DAQ_BENCH, extra=["--time", "virtual", "--set", "time.cpu_time=fixed"]) as emu:
            r = emu.run([os.path.join(BIN, "daqmx_conformance")], timeout=120)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertRegex(r.stdout, r"\n\d+ checks, 0 failed\n")
        self.assertGreater(int(r.stdout.split(" checks")[0].split("\n")[-1]), 250)
        self.assertIn("hwtsp 20 periods in 0.1000 s, 0 late", r.stdout)

    def test_python_client_of_the_generic_attribute_functions(self):
        # tests/integration/daqmx_attributes_client.py calls DAQmxGet/Set/Reset…Attribute the way
        # NI's Python package does (fixed parameters declared, the rest variadic): every group,
        # the size queries, NI's error codes, and settings that take effect (a range that clips
        # the 1.2345 V input, where a read starts). In virtual time and in wall-clock time.
        client = os.path.join(SRC, "tests", "integration", "daqmx_attributes_client.py")
        for mode in ("virtual", "wall"):
            with self.subTest(time=mode), Emulator(DAQ_BENCH, extra=["--time", mode]) as emu:
                r = emu.run(["/usr/bin/python3", client], timeout=120)
                self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
                self.assertRegex(r.stdout, r"(?m)^(1[89]\d|[2-9]\d\d) checks, 0 failed$")

    def test_python_ctypes_finds_the_library_and_lists_devices(self):
        with Emulator(DAQ_BENCH) as emu:
            r = emu.python(CTYPES_CLIENT)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("found libnidaqmx.so.1", r.stdout)
        self.assertIn("status 0 devices Dev1, Dev2", r.stdout)
        self.assertIn("Dev2 PCI-6221 14643", r.stdout)

    def test_python_callbacks_of_the_software_events(self):
        # As NI's Python package registers them: ctypes CFUNCTYPE callbacks with the value
        # pointer; every 25 of 100 samples at 1 kHz, then done. In virtual time the callbacks come
        # at 25, 50, 75 and 100 ms of the run's clock.
        code = (
            "import ctypes, ctypes.util, time\n"
            "lib = ctypes.CDLL(ctypes.util.find_library('nidaqmx'))\n"
            "EveryN = ctypes.CFUNCTYPE(ctypes.c_int32, ctypes.c_void_p, ctypes.c_int32, ctypes.c_uint32, ctypes.c_void_p)\n"
            "Done = ctypes.CFUNCTYPE(ctypes.c_int32, ctypes.c_void_p, ctypes.c_int32, ctypes.c_void_p)\n"
            "t = ctypes.c_void_p()\n"
            "assert lib.DAQmxCreateTask(b'ev', ctypes.byref(t)) == 0\n"
            "assert lib.DAQmxCreateAIVoltageChan(t, b'Dev1/ai0', b'', 10083, ctypes.c_double(-10), ctypes.c_double(10), 10348, None) == 0\n"
            "assert lib.DAQmxCfgSampClkTiming(t, None, ctypes.c_double(1000), 10280, 10178, ctypes.c_uint64(100)) == 0\n"
            "seen = []\n"
            "t0 = time.monotonic()\n"
            "def every(task, kind, n, data):\n"
            "    buf = (ctypes.c_double * n)(); got = ctypes.c_int32()\n"
            "    st = lib.DAQmxReadAnalogF64(ctypes.c_void_p(task), n, ctypes.c_double(1), 0, buf, n, ctypes.byref(got), None)\n"
            "    seen.append((round((time.monotonic() - t0) * 1000), st, got.value, round(buf[0], 3)))\n"
            "    return 0\n"
            "done = []\n"
            "def finished(task, status, data):\n"
            "    done.append(status); return 0\n"
            "cb_every, cb_done = EveryN(every), Done(finished)\n"
            "assert lib.DAQmxRegisterEveryNSamplesEvent(t, 1, 25, 0, cb_every, None) == 0\n"
            "assert lib.DAQmxRegisterDoneEvent(t, 0, cb_done, None) == 0\n"
            "t0 = time.monotonic()\n"
            "assert lib.DAQmxStartTask(t) == 0\n"
            "while not done: time.sleep(0.001)\n"
            "import json; print(json.dumps([seen, done]))\n")
        with Emulator(DAQ_BENCH, extra=["--time", "virtual", "--set", "time.cpu_time=fixed"]) as emu:
            r = emu.python(code)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        seen, done = json.loads(r.stdout)
        self.assertEqual(seen, [[25, 0, 25, 1.234], [50, 0, 25, 1.234], [75, 0, 25, 1.234],
                                [100, 0, 25, 1.234]])
        self.assertEqual(done, [0])

    def test_library_has_the_ni_soname_and_a_dev_link(self):
        so = os.path.join(LIB_DIR, "libnidaqmx.so")
        self.assertTrue(os.path.islink(so))
        out = subprocess.run(["objdump", "-p", so], capture_output=True, text=True, check=True).stdout
        self.assertIn("SONAME               libnidaqmx.so.1", out)

    def test_without_an_emulator_every_call_says_how_to_run(self):
        env = dict(os.environ, LD_LIBRARY_PATH=LIB_DIR)
        env.pop("HIL_CONNECT", None)
        code = ("import ctypes\nlib = ctypes.CDLL('libnidaqmx.so.1')\n"
                "t = ctypes.c_void_p()\nprint(lib.DAQmxCreateTask(b'x', ctypes.byref(t)))\n"
                "print(lib.DAQmxGetSysDevNames(None, 0))\n"
                "buf = ctypes.create_string_buffer(512)\nlib.DAQmxGetExtendedErrorInfo(buf, 512)\n"
                "print(buf.value.decode())\n")
        r = subprocess.run(["/usr/bin/python3", "-c", code], capture_output=True, text=True, env=env, timeout=30)
        self.assertEqual(r.returncode, 0, r.stderr)
        lines = r.stdout.splitlines()
        self.assertEqual(lines[0], "0")  # creating a task needs no device
        self.assertEqual(lines[1], "-201003")
        self.assertIn("the hil bridge (libhil_preload.so) is not loaded", r.stdout)
        self.assertIn("hil run", r.stdout)

    def test_an_emulator_that_went_away_gives_an_error_naming_it(self):
        code = ("import ctypes, os, signal, sys\nlib = ctypes.CDLL('libnidaqmx.so.1')\n"
                "print(lib.DAQmxGetSysDevNames(None, 0))\n"
                "sys.stdout.flush()\nsys.stdin.readline()\n"  # the test stops the emulator here
                "t = ctypes.c_void_p()\nlib.DAQmxCreateTask(b'late', ctypes.byref(t))\n"
                "lib.DAQmxCreateAOVoltageChan(t, b'Dev1/ao0', b'', ctypes.c_double(-10), ctypes.c_double(10), 10348, None)\n"
                "print(lib.DAQmxWriteAnalogScalarF64(t, 1, ctypes.c_double(1.0), ctypes.c_double(1.0), None))\n"
                "buf = ctypes.create_string_buffer(512)\nlib.DAQmxGetExtendedErrorInfo(buf, 512)\n"
                "print(buf.value.decode())\n")
        with Emulator(DAQ_BENCH) as emu:
            p = subprocess.Popen(emu.command(["/usr/bin/python3", "-c", code]), stdin=subprocess.PIPE,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            first = p.stdout.readline().strip()
            emu.stop()
            out, err = p.communicate("\n", timeout=30)
        self.assertEqual(first, str(len("Dev1, Dev2") + 1))
        lines = out.splitlines()
        self.assertEqual(lines[0], "-201003", out + err)
        self.assertIn(emu.endpoint, out)

    def test_a_hung_emulator_costs_a_read_its_own_timeout(self):
        # A continuous AI task runs; the emulator stops (SIGSTOP) and a read of samples that are
        # not there yet with a 0.3 s timeout fails after about that, not the 5 s a request may
        # otherwise wait for the engine.
        code = ("import ctypes, sys, time\nlib = ctypes.CDLL('libnidaqmx.so.1')\n"
                "t = ctypes.c_void_p()\nok = lib.DAQmxCreateTask(b'hung', ctypes.byref(t))\n"
                "ok |= lib.DAQmxCreateAIVoltageChan(t, b'Dev1/ai0', b'', 10083, ctypes.c_double(-10), ctypes.c_double(10), "
                "10348, None)\n"
                "ok |= lib.DAQmxCfgSampClkTiming(t, b'', ctypes.c_double(1000), 10280, 10123, ctypes.c_uint64(1000))\n"
                "ok |= lib.DAQmxStartTask(t)\n"
                "data = (ctypes.c_double * 5000)()\nn = ctypes.c_int32()\n"
                "ok |= lib.DAQmxReadAnalogF64(t, 10, ctypes.c_double(5.0), 0, data, 5000, ctypes.byref(n), None)\n"
                "print('ready', ok, n.value)\nsys.stdout.flush()\nsys.stdin.readline()\n"  # the test hangs it here
                "t0 = time.monotonic()\n"
                "r = lib.DAQmxReadAnalogF64(t, 5000, ctypes.c_double(0.3), 0, data, 5000, ctypes.byref(n), None)\n"
                "print('read', r, round(time.monotonic() - t0, 3))\n")
        with Emulator(DAQ_BENCH) as emu:
            p = subprocess.Popen(emu.command(["/usr/bin/python3", "-c", code]), stdin=subprocess.PIPE,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            first = p.stdout.readline().split()
            emu.proc.send_signal(signal.SIGSTOP)
            try:
                out, err = p.communicate("\n", timeout=30)
            finally:
                emu.proc.send_signal(signal.SIGCONT)
        self.assertEqual(first, ["ready", "0", "10"], err)
        words = out.split()
        self.assertEqual(words[0], "read", out + err)
        self.assertEqual(int(words[1]), -201003, out + err)  # DAQmxErrorDevCannotBeAccessed
        self.assertGreaterEqual(float(words[2]), 0.29)
        self.assertLess(float(words[2]), 2.0, out + err)


class PlantLinearizeTest(unittest.TestCase):
    def linearize(self, *args):
        return subprocess.run([os.path.join(BIN, "hil"), "plant", "linearize", *args], capture_output=True, text=True,
                              timeout=30)

    def test_double_pendulum_prints_one_json_object_with_the_thesis_numbers(self):
        import json
        r = self.linearize("double_pendulum")
        self.assertEqual(r.returncode, 0, r.stderr)
        j = json.loads(r.stdout)
        for key in ("A", "B", "C", "D", "eigenvalues", "states", "inputs", "outputs"):
            self.assertIn(key, j)
        self.assertEqual(j["inputs"], ["v"])
        self.assertEqual(len(j["A"]), 6)
        self.assertAlmostEqual(j["A"][3][1], 660.1577, places=3)
        self.assertAlmostEqual(j["B"][1][0], 25.6674, places=3)
        re = sorted(e[0] for e in j["eigenvalues"])
        for got, want in zip(re, [-167.55, -10.12, -4.00, 0.0, 4.02, 10.13]):
            self.assertAlmostEqual(got, want, delta=0.006)
        # The elbow encoder's row of C: rod 2 relative to rod 1.
        elbow = j["outputs"].index("elbow_rad")
        self.assertEqual(j["C"][elbow], [0.0, 0.0, -1.0, 0.0, 1.0, 0.0])

    def test_set_overrides_a_parameter_and_bad_keys_are_named(self):
        import json
        heavy = json.loads(self.linearize("double_pendulum", "--set", "cart_mass_kg=2.0").stdout)
        base = json.loads(self.linearize("double_pendulum").stdout)
        self.assertNotAlmostEqual(heavy["B"][1][0], base["B"][1][0], places=2)
        r = self.linearize("double_pendulum", "--set", "cart_mas_kg=2.0")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("cart_mas_kg", r.stderr)
        r = self.linearize("no_such_plant")
        self.assertIn("unknown plant type", r.stderr)


if __name__ == "__main__":
    unittest.main()
