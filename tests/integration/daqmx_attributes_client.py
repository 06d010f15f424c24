# SPDX-License-Identifier: MIT
"""A Python client of NI's generic attribute functions, written for hil-bridge's drop-in
libnidaqmx.so.1: it loads the library the way NI's Python package does (ctypes,
find_library('nidaqmx')), declares only the fixed parameters (the variadic tail is passed as
ctypes values: a pointer and, for strings and arrays, a size; setters the value itself), and
checks every attribute group against the PCI-6221's facts and NI's error codes. Run it through
the bridge (`hil exec`) against `hil serve scenarios/daq_bench.toml` (tests/integration/
test_daqmx_attributes.py). Prints one line per failed check and "N checks, M failed"."""
import ctypes
import ctypes.util
import sys
import time

lib = ctypes.CDLL(ctypes.util.find_library("nidaqmx"))
c_int32, c_uint32, c_uint64, c_double = ctypes.c_int32, ctypes.c_uint32, ctypes.c_uint64, ctypes.c_double
TaskHandle = ctypes.c_void_p

# NI's attribute ids and values (NIDAQmx.h); the board's facts (docs/references/devices.md §3).
SYS_DEV_NAMES, SYS_TASKS, SYS_MAJOR, SYS_MINOR, SYS_UPDATE = 0x193B, 0x1267, 0x1272, 0x1923, 0x2F22
DEV_PRODUCT_TYPE, DEV_PRODUCT_CATEGORY, DEV_PRODUCT_NUM, DEV_SERIAL = 0x0631, 0x29A9, 0x231D, 0x0632
DEV_IS_SIMULATED, DEV_BUS_TYPE, DEV_AI_CHANS, DEV_AI_RNGS = 0x22CA, 0x2326, 0x231E, 0x2990
DEV_AI_MAX_SINGLE, DEV_AI_MEAS_TYPES, DEV_CI_MAX_SIZE, DEV_CI_TIMEBASE = 0x298C, 0x2FD2, 0x299F, 0x29A0
DEV_AO_RNGS, DEV_TERMINALS = 0x299B, 0x2A40
PHYS_AI_TERM_CFGS, PHYS_AO_TERM_CFGS, PHYS_DI_PORT_WIDTH = 0x2342, 0x29A3, 0x29A4
TASK_NAME, TASK_CHANNELS, TASK_NUM_CHANS, TASK_DEVICES, TASK_NUM_DEVICES, TASK_COMPLETE = (
    0x1276, 0x1273, 0x2181, 0x230E, 0x29BA, 0x1274)
CHAN_TYPE, PHYSICAL_CHAN_NAME, CHAN_DESCR = 0x187F, 0x18F5, 0x1926
AI_MAX, AI_MIN, AI_TERM_CFG, AI_RNG_HIGH, AI_RNG_LOW, AI_RESOLUTION, AI_RES_UNITS = (
    0x17DD, 0x17DE, 0x1097, 0x1815, 0x1816, 0x1765, 0x1764)
AO_MAX, AO_MIN = 0x1186, 0x1187
CI_DECODING, CI_PULSES_PER_REV, CI_A_TERM = 0x21E6, 0x0875, 0x219D
SAMP_TIMING_TYPE, SAMP_MODE, SAMP_PER_CHAN, SAMP_CLK_RATE, SAMP_CLK_MAX_RATE = (
    0x1347, 0x1300, 0x1310, 0x1344, 0x22C8)
START_TRIG_TYPE = 0x1393
READ_RELATIVE_TO, READ_OFFSET, READ_AUTO_START, READ_OVERWRITE, READ_CURR_POS = (
    0x190A, 0x190B, 0x1826, 0x1211, 0x1221)
READ_AVAIL, READ_TOTAL, READ_NUM_CHANS, READ_WAIT_MODE, READ_RAW_WIDTH = (
    0x1223, 0x192A, 0x217B, 0x2232, 0x217A)
WRITE_NUM_CHANS, WRITE_RAW_WIDTH, WRITE_TOTAL_GENERATED = 0x217E, 0x217D, 0x192B
EXPORTED_SAMP_CLK_TERM, SCALE_DESCR, WATCHDOG_TIMEOUT = 0x1663, 0x1226, 0x21A9

VAL_RSE, VAL_NRSE, VAL_DIFF, VAL_VOLTS, VAL_AI, VAL_CI = 10083, 10078, 10106, 10348, 10100, 10131
VAL_ON_DEMAND, VAL_SAMP_CLK, VAL_CONT, VAL_FINITE, VAL_RISING = 10390, 10388, 10123, 10178, 10280
VAL_NONE, VAL_DIG_EDGE, VAL_MSERIES, VAL_PCI, VAL_VOLTAGE, VAL_BITS = 10230, 10150, 14643, 12582, 10322, 10109
VAL_FIRST_SAMPLE, VAL_CURR_READ_POS, VAL_MOST_RECENT = 10424, 10425, 10428
VAL_OVERWRITE, VAL_DO_NOT_OVERWRITE, VAL_POLL, VAL_X4, VAL_X2, VAL_DEGREES = 10252, 10159, 12524, 10092, 10091, 10146

E_NOT_SUPPORTED, E_INVALID_VALUE, E_CANNOT_SET, E_CANNOT_RESET = -200452, -200077, -200231, -200236
E_ARRAY_TOO_SMALL, E_INCONSISTENT, E_NO_SCALE, E_NOT_WATCHDOG = -200234, -200106, -200378, -200635
E_NULL, E_DEVICE, E_PHYS_CHAN, E_RUNNING, E_NO_LONGER, E_AUTOSTART = (
    -200230, -200220, -200170, -200557, -200279, -200473)
E_NOT_OUTPUT_BUFFERED, W_TRUNCATED = -200454, 200026

# As NI's package declares them: the fixed parameters only (the rest is variadic).
for name, fixed in [
    ("DAQmxGetSystemInfoAttribute", [c_int32]),
    ("DAQmxGetDeviceAttribute", [ctypes.c_char_p, c_int32]),
    ("DAQmxGetPhysicalChanAttribute", [ctypes.c_char_p, c_int32]),
    ("DAQmxGetScaleAttribute", [ctypes.c_char_p, c_int32]),
    ("DAQmxGetTaskAttribute", [TaskHandle, c_int32]),
    ("DAQmxGetTimingAttribute", [TaskHandle, c_int32]),
    ("DAQmxSetTimingAttribute", [TaskHandle, c_int32]),
    ("DAQmxGetTrigAttribute", [TaskHandle, c_int32]),
    ("DAQmxSetTrigAttribute", [TaskHandle, c_int32]),
    ("DAQmxGetReadAttribute", [TaskHandle, c_int32]),
    ("DAQmxSetReadAttribute", [TaskHandle, c_int32]),
    ("DAQmxGetWriteAttribute", [TaskHandle, c_int32]),
    ("DAQmxGetExportedSignalAttribute", [TaskHandle, c_int32]),
    ("DAQmxSetExportedSignalAttribute", [TaskHandle, c_int32]),
    ("DAQmxGetChanAttribute", [TaskHandle, ctypes.c_char_p, c_int32]),
    ("DAQmxSetChanAttribute", [TaskHandle, ctypes.c_char_p, c_int32]),
    ("DAQmxGetTimingAttributeEx", [TaskHandle, ctypes.c_char_p, c_int32]),
    ("DAQmxGetWatchdogAttribute", [TaskHandle, ctypes.c_char_p, c_int32]),
    ("DAQmxResetChanAttribute", [TaskHandle, ctypes.c_char_p, c_int32]),
    ("DAQmxResetTimingAttribute", [TaskHandle, c_int32]),
    ("DAQmxResetReadAttribute", [TaskHandle, c_int32]),
    ("DAQmxCreateTask", [ctypes.c_char_p, ctypes.POINTER(TaskHandle)]),
    ("DAQmxStartTask", [TaskHandle]),
    ("DAQmxTaskControl", [TaskHandle, c_int32]),
    ("DAQmxStopTask", [TaskHandle]),
    ("DAQmxClearTask", [TaskHandle]),
    ("DAQmxCreateAIVoltageChan", [TaskHandle, ctypes.c_char_p, ctypes.c_char_p, c_int32, c_double,
                                  c_double, c_int32, ctypes.c_char_p]),
    ("DAQmxCreateAOVoltageChan", [TaskHandle, ctypes.c_char_p, ctypes.c_char_p, c_double, c_double,
                                  c_int32, ctypes.c_char_p]),
    ("DAQmxCreateCIAngEncoderChan", [TaskHandle, ctypes.c_char_p, ctypes.c_char_p, c_int32, c_uint32,
                                     c_double, c_int32, c_int32, c_uint32, c_double, ctypes.c_char_p]),
    ("DAQmxCfgSampClkTiming", [TaskHandle, ctypes.c_char_p, c_double, c_int32, c_int32, c_uint64]),
    ("DAQmxReadAnalogF64", [TaskHandle, c_int32, c_double, c_uint32, ctypes.POINTER(c_double), c_uint32,
                            ctypes.POINTER(c_int32), ctypes.c_void_p]),
    ("DAQmxWriteAnalogScalarF64", [TaskHandle, c_uint32, c_double, c_double, ctypes.c_void_p]),
    ("DAQmxGetExtendedErrorInfo", [ctypes.c_char_p, c_uint32]),
    ("DAQmxCreateDIChan", [TaskHandle, ctypes.c_char_p, ctypes.c_char_p, c_int32]),
    ("DAQmxCreateDOChan", [TaskHandle, ctypes.c_char_p, ctypes.c_char_p, c_int32]),
    ("DAQmxWriteDigitalLines", [TaskHandle, c_int32, c_uint32, c_double, c_uint32, ctypes.POINTER(ctypes.c_uint8),
                                ctypes.POINTER(c_int32), ctypes.c_void_p]),
    ("DAQmxReadDigitalLines", [TaskHandle, c_int32, c_double, c_uint32, ctypes.POINTER(ctypes.c_uint8), c_uint32,
                               ctypes.POINTER(c_int32), ctypes.POINTER(c_int32), ctypes.c_void_p]),
    ("DAQmxReadDigitalU32", [TaskHandle, c_int32, c_double, c_uint32, ctypes.POINTER(c_uint32), c_uint32,
                             ctypes.POINTER(c_int32), ctypes.c_void_p]),
    ("DAQmxReadCounterF64Ex", [TaskHandle, c_int32, c_double, c_uint32, ctypes.POINTER(c_double), c_uint32,
                               ctypes.POINTER(c_int32), ctypes.c_void_p]),
    ("DAQmxReadCounterScalarF64", [TaskHandle, c_double, ctypes.POINTER(c_double), ctypes.c_void_p]),
    ("DAQmxGetErrorString", [c_int32, ctypes.c_char_p, c_uint32]),
]:
    getattr(lib, name).argtypes = fixed
    getattr(lib, name).restype = c_int32

checks = failed = 0


def check(ok, what):
    global checks, failed
    checks += 1
    if not ok:
        failed += 1
        print("FAILED:", what)


def extended():
    buf = ctypes.create_string_buffer(2048)
    lib.DAQmxGetExtendedErrorInfo(buf, 2048)
    return buf.value.decode()


def string_of(fn, *head):
    """NI's package's loop: a size-0 call returns the size needed, then the real call."""
    need = fn(*head, ctypes.create_string_buffer(0), c_uint32(0))
    if need < 0:
        return need, None
    buf = ctypes.create_string_buffer(need)
    status = fn(*head, buf, c_uint32(need))
    return status, buf.value.decode()


def array_of(fn, ctype, *head):
    n = fn(*head, None, c_uint32(0))
    if n < 0:
        return n, None
    arr = (ctype * n)()
    status = fn(*head, arr, c_uint32(n))
    return status, list(arr)


def scalar_of(fn, ctype, *head):
    v = ctype()
    status = fn(*head, ctypes.byref(v))
    return status, v.value


def expect_error(status, code, what, mention=None):
    check(status == code, f"{what}: status {status}, expected {code}")
    if mention is not None:
        text = extended()
        check(mention in text, f"{what}: the extended error does not say {mention!r}: {text!r}")


# --- system ---
sysattr = lib.DAQmxGetSystemInfoAttribute
st, names = string_of(sysattr, SYS_DEV_NAMES)
check(st == 0 and names == "Dev1, Dev2", f"Sys.DevNames {st} {names!r}")
check(sysattr(SYS_DEV_NAMES, None, c_uint32(0)) == len("Dev1, Dev2") + 1, "size query counts the NUL")
small = ctypes.create_string_buffer(4)
check(sysattr(SYS_DEV_NAMES, small, c_uint32(4)) == W_TRUNCATED and small.value == b"Dev",
      "a short buffer: truncated, warning 200026")
check(scalar_of(sysattr, c_uint32, SYS_MAJOR) == (0, 25), "Sys.NIDAQMajorVersion 25")
check(scalar_of(sysattr, c_uint32, SYS_MINOR) == (0, 5), "Sys.NIDAQMinorVersion 5")
check(scalar_of(sysattr, c_uint32, SYS_UPDATE) == (0, 0), "Sys.NIDAQUpdateVersion 0")
check(string_of(sysattr, SYS_TASKS) == (0, ""), "Sys.Tasks: none saved")
expect_error(sysattr(0x7FFF, ctypes.byref(c_int32()), c_uint32(0)), E_NOT_SUPPORTED, "unknown id",
             "0x7FFF")
expect_error(sysattr(DEV_PRODUCT_TYPE, ctypes.create_string_buffer(64), c_uint32(64)), E_NOT_SUPPORTED,
             "a device attribute asked of the system", "is a device attribute")
expect_error(sysattr(SYS_MAJOR, None), E_NULL, "NULL value")

# --- device ---
dev = lib.DAQmxGetDeviceAttribute
check(string_of(dev, b"Dev1", DEV_PRODUCT_TYPE) == (0, "PCI-6221"), "Dev.ProductType")
check(scalar_of(dev, c_int32, b"Dev1", DEV_PRODUCT_CATEGORY) == (0, VAL_MSERIES), "Dev.ProductCategory")
check(scalar_of(dev, c_uint32, b"Dev1", DEV_PRODUCT_NUM) == (0, 0x70AF), "Dev.ProductNum 0x70AF")
check(scalar_of(dev, c_uint32, b"Dev1", DEV_SERIAL) == (0, 0x01A2B3C4), "Dev.SerialNum of Dev1")
check(scalar_of(dev, c_uint32, b"Dev2", DEV_SERIAL) == (0, 0x01A2B3C5), "Dev.SerialNum of Dev2")
check(scalar_of(dev, c_uint32, b"Dev1", DEV_IS_SIMULATED) == (0, 0), "Dev.IsSimulated false")
check(scalar_of(dev, c_int32, b"Dev1", DEV_BUS_TYPE) == (0, VAL_PCI), "Dev.BusType PCI")
st, chans = string_of(dev, b"Dev1", DEV_AI_CHANS)
check(st == 0 and chans.split(", ") == [f"Dev1/ai{i}" for i in range(16)], f"Dev.AI.PhysicalChans {chans!r}")
check(dev(b"Dev1", DEV_AI_RNGS, None, c_uint32(0)) == 8, "AI.VoltageRngs: 8 elements needed")
check(array_of(dev, c_double, b"Dev1", DEV_AI_RNGS) == (0, [-10, 10, -5, 5, -1, 1, -0.2, 0.2]),
      "Dev.AI.VoltageRngs: ±10, ±5, ±1, ±0.2 V")
expect_error(dev(b"Dev1", DEV_AI_RNGS, (c_double * 4)(), c_uint32(4)), E_ARRAY_TOO_SMALL, "short array")
check(array_of(dev, c_double, b"Dev1", DEV_AO_RNGS) == (0, [-10, 10]), "Dev.AO.VoltageRngs ±10 V")
check(array_of(dev, c_int32, b"Dev1", DEV_AI_MEAS_TYPES) == (0, [VAL_VOLTAGE]), "Dev.AI.SupportedMeasTypes")
check(scalar_of(dev, c_double, b"Dev1", DEV_AI_MAX_SINGLE) == (0, 250e3), "Dev.AI.MaxSingleChanRate 250 kS/s")
check(scalar_of(dev, c_uint32, b"Dev1", DEV_CI_MAX_SIZE) == (0, 32), "Dev.CI.MaxSize 32 bits")
check(scalar_of(dev, c_double, b"Dev1", DEV_CI_TIMEBASE) == (0, 80e6), "Dev.CI.MaxTimebase 80 MHz")
st, terms = string_of(dev, b"Dev1", DEV_TERMINALS)
check(st == 0 and "/Dev1/PFI15" in terms and "/Dev1/ai/SampleClock" in terms, f"Dev.Terminals {terms!r}")
expect_error(dev(b"Dev9", DEV_PRODUCT_TYPE, ctypes.create_string_buffer(8), c_uint32(8)), E_DEVICE,
             "unknown device", "Dev9")

# --- physical channel ---
phys = lib.DAQmxGetPhysicalChanAttribute
check(scalar_of(phys, c_int32, b"Dev1/ai0", PHYS_AI_TERM_CFGS) == (0, 1 | 2 | 4), "ai0: RSE, NRSE, Diff")
check(scalar_of(phys, c_int32, b"Dev1/ai8", PHYS_AI_TERM_CFGS) == (0, 1 | 2), "ai8: RSE, NRSE (Diff's negative)")
check(scalar_of(phys, c_int32, b"/Dev1/ao1", PHYS_AO_TERM_CFGS) == (0, 1), "ao1: RSE")
check(scalar_of(phys, c_uint32, b"Dev1/port0", PHYS_DI_PORT_WIDTH) == (0, 8), "port0: 8 lines")
expect_error(phys(b"Dev1/ai16", PHYS_AI_TERM_CFGS, ctypes.byref(c_int32())), E_PHYS_CHAN, "ai16", "ai16")
expect_error(phys(b"Dev1/ctr0", PHYS_AI_TERM_CFGS, ctypes.byref(c_int32())), E_NOT_SUPPORTED,
             "an AI attribute of a counter", "ctr0")

# --- task and channel ---
t = TaskHandle()
check(lib.DAQmxCreateTask(b"attr", ctypes.byref(t)) == 0, "create task")
check(lib.DAQmxCreateAIVoltageChan(t, b"Dev1/ai0:1", b"", VAL_RSE, -10.0, 10.0, VAL_VOLTS, None) == 0,
      "AI channels")
task = lib.DAQmxGetTaskAttribute
check(string_of(task, t, TASK_NAME) == (0, "attr"), "Task.Name")
check(string_of(task, t, TASK_CHANNELS) == (0, "Dev1/ai0, Dev1/ai1"), "Task.Channels")
check(scalar_of(task, c_uint32, t, TASK_NUM_CHANS) == (0, 2), "Task.NumChans")
check(string_of(task, t, TASK_DEVICES) == (0, "Dev1"), "Task.Devices")
check(scalar_of(task, c_uint32, t, TASK_NUM_DEVICES) == (0, 1), "Task.NumDevices")
check(scalar_of(task, c_uint32, t, TASK_COMPLETE) == (0, 1), "Task.Complete before start")

get, set_, reset = lib.DAQmxGetChanAttribute, lib.DAQmxSetChanAttribute, lib.DAQmxResetChanAttribute
check(scalar_of(get, c_int32, t, b"", CHAN_TYPE) == (0, VAL_AI), "ChanType of all channels")
check(string_of(get, t, b"Dev1/ai1", PHYSICAL_CHAN_NAME) == (0, "Dev1/ai1"), "PhysicalChanName")
check(scalar_of(get, c_double, t, b"", AI_MAX) == (0, 10.0), "AI.Max of both")
check(scalar_of(get, c_double, t, b"Dev1/ai0", AI_RESOLUTION) == (0, 16.0), "AI.Resolution 16")
check(scalar_of(get, c_int32, t, b"Dev1/ai0", AI_RES_UNITS) == (0, VAL_BITS), "AI.ResolutionUnits bits")
check(set_(t, b"Dev1/ai0", AI_MIN, c_double(-1.0)) == 0, "set AI.Min -1 on ai0 (range still ±10)")
check(set_(t, b"Dev1/ai0", AI_MAX, c_double(1.0)) == 0, "set AI.Max 1 on ai0")
check(scalar_of(get, c_double, t, b"Dev1/ai0", AI_RNG_HIGH) == (0, 1.0), "ai0's range is now ±1 V")
check(scalar_of(get, c_double, t, b"Dev1/ai1", AI_RNG_HIGH) == (0, 10.0), "ai1 keeps ±10 V")
expect_error(get(t, b"", AI_MAX, ctypes.byref(c_double())), E_INCONSISTENT, "AI.Max differs", "AI_Max")
expect_error(set_(t, b"Dev1/ai0", AI_MAX, c_double(20.0)), E_INVALID_VALUE, "AI.Max 20 V", "AI.Max")
check(scalar_of(get, c_double, t, b"Dev1/ai0", AI_MAX) == (0, 1.0), "a refused value changes nothing")
expect_error(set_(t, b"", AI_TERM_CFG, c_int32(12345)), E_INVALID_VALUE, "AI.TermCfg 12345", "DAQmx_Val_Diff")
check(set_(t, b"Dev1/ai1", AI_TERM_CFG, c_int32(VAL_NRSE)) == 0, "set AI.TermCfg NRSE on ai1")
check(scalar_of(get, c_int32, t, b"Dev1/ai1", AI_TERM_CFG) == (0, VAL_NRSE), "AI.TermCfg reads NRSE")
check(scalar_of(get, c_int32, t, b"Dev1/ai0", AI_TERM_CFG) == (0, VAL_RSE), "ai0 stays RSE")
check(set_(t, b"Dev1/ai0", CHAN_DESCR, b"reference input") == 0, "set ChanDescr")
check(string_of(get, t, b"Dev1/ai0", CHAN_DESCR) == (0, "reference input"), "ChanDescr reads back")
expect_error(set_(t, b"Dev1/ai0", CHAN_TYPE, c_int32(VAL_CI)), E_CANNOT_SET, "set ChanType", "read-only")
expect_error(reset(t, b"Dev1/ai0", CHAN_TYPE), E_CANNOT_RESET, "reset ChanType")
expect_error(get(t, b"Dev1/ai0", CI_DECODING, ctypes.byref(c_int32())), E_NOT_SUPPORTED,
             "a CI attribute of an AI channel", "applies to CI channels")
expect_error(get(t, b"Dev1/ai5", AI_MAX, ctypes.byref(c_double())), -200087, "a channel not in the task")

# A setting the emulation honours: ai0 (1.2345 V from the scenario) read on ±1 V clips at the
# range's top code, 32767 LSB of 2 V / 65536; back on ±10 V it reads 1.2345 V within an LSB.
data, read = (c_double * 2)(), c_int32()
check(lib.DAQmxReadAnalogF64(t, 1, 10.0, 0, data, 2, ctypes.byref(read), None) == 0, "read on ±1 V")
check(abs(data[0] - 32767 * 2.0 / 65536) < 1e-9, f"ai0 clips at the ±1 V range's top: {data[0]}")
expect_error(set_(t, b"Dev1/ai0", AI_MAX, c_double(5.0)), E_RUNNING, "set while running")
lib.DAQmxStopTask(t)
check(reset(t, b"Dev1/ai0", AI_MAX) == 0 and reset(t, b"Dev1/ai0", AI_MIN) == 0, "reset AI.Max/Min")
check(scalar_of(get, c_double, t, b"", AI_MAX) == (0, 10.0), "AI.Max back to 10 (as created)")
check(scalar_of(get, c_double, t, b"Dev1/ai0", AI_RNG_HIGH) == (0, 10.0), "range back to ±10 V")
check(lib.DAQmxReadAnalogF64(t, 1, 10.0, 0, data, 2, ctypes.byref(read), None) == 0, "read on ±10 V")
check(abs(data[0] - 1.2345) < 20.0 / 65536, f"ai0 reads 1.2345 V on ±10 V: {data[0]}")
lib.DAQmxStopTask(t)

# --- timing ---
tget, tset = lib.DAQmxGetTimingAttribute, lib.DAQmxSetTimingAttribute
check(scalar_of(tget, c_int32, t, SAMP_TIMING_TYPE) == (0, VAL_ON_DEMAND), "on demand at first")
rateless = TaskHandle()
lib.DAQmxCreateTask(b"rateless", ctypes.byref(rateless))
lib.DAQmxCreateAIVoltageChan(rateless, b"Dev1/ai2", b"", VAL_RSE, -10.0, 10.0, VAL_VOLTS, None)
check(tset(rateless, SAMP_MODE, c_int32(VAL_CONT)) == 0, "SampMode before any rate")
expect_error(lib.DAQmxTaskControl(rateless, 2), E_INVALID_VALUE, "Verify of a clocked task with no rate",
             "DAQmx_SampClk_Rate")
expect_error(tset(rateless, SAMP_CLK_RATE, c_double(0.0)), E_INVALID_VALUE, "a rate of 0")
lib.DAQmxClearTask(rateless)
expect_error(tget(t, SAMP_MODE, ctypes.byref(c_int32())), E_NOT_SUPPORTED, "SampMode of on-demand")
expect_error(tset(t, SAMP_CLK_RATE, c_double(1e6)), E_INVALID_VALUE, "1 MS/s", "250000")
check(tset(t, SAMP_CLK_RATE, c_double(1000.0)) == 0, "SampClk.Rate 1000")
check(tset(t, SAMP_MODE, c_int32(VAL_CONT)) == 0, "SampQuant.SampMode continuous")
check(tset(t, SAMP_PER_CHAN, c_uint64(2000)) == 0, "SampQuant.SampPerChan 2000 (uInt64)")
check(scalar_of(tget, c_int32, t, SAMP_TIMING_TYPE) == (0, VAL_SAMP_CLK), "now sample-clocked")
check(scalar_of(tget, c_double, t, SAMP_CLK_RATE) == (0, 1000.0), "rate reads back")
check(scalar_of(tget, c_uint64, t, SAMP_PER_CHAN) == (0, 2000), "samples per channel read back")
check(scalar_of(tget, c_double, t, SAMP_CLK_MAX_RATE) == (0, 125e3), "SampClk.MaxRate: 250 kS/s over 2 channels")
check(scalar_of(lib.DAQmxGetTimingAttributeEx, c_int32, t, b"Dev1", SAMP_MODE) == (0, VAL_CONT), "Ex form")
expect_error(lib.DAQmxGetTimingAttributeEx(t, b"Dev2", SAMP_MODE, ctypes.byref(c_int32())), E_DEVICE,
             "Ex form, another device", "Dev2")

# --- trigger, exported signals, scale, watchdog ---
check(scalar_of(lib.DAQmxGetTrigAttribute, c_int32, t, START_TRIG_TYPE) == (0, VAL_NONE), "no start trigger")
expect_error(lib.DAQmxSetTrigAttribute(t, START_TRIG_TYPE, c_int32(VAL_DIG_EDGE)), E_INVALID_VALUE,
             "a digital edge start trigger", "DAQmx_Val_None")
check(string_of(lib.DAQmxGetExportedSignalAttribute, t, EXPORTED_SAMP_CLK_TERM) == (0, ""), "nothing exported")
expect_error(lib.DAQmxSetExportedSignalAttribute(t, EXPORTED_SAMP_CLK_TERM, b"/Dev1/PFI0"), E_NOT_SUPPORTED,
             "export the sample clock", "not emulated")
expect_error(lib.DAQmxGetScaleAttribute(b"myScale", SCALE_DESCR, ctypes.create_string_buffer(8), c_uint32(8)),
             E_NO_SCALE, "a custom scale", "myScale")
expect_error(lib.DAQmxGetWatchdogAttribute(t, b"", WATCHDOG_TIMEOUT, ctypes.byref(c_double())),
             E_NOT_WATCHDOG, "a watchdog attribute", "watchdog")

# --- read: where a read starts (ai1 is the loopback of ao0) ---
rget, rset = lib.DAQmxGetReadAttribute, lib.DAQmxSetReadAttribute
ao = TaskHandle()
lib.DAQmxCreateTask(b"loop", ctypes.byref(ao))
lib.DAQmxCreateAOVoltageChan(ao, b"Dev1/ao0", b"", -10.0, 10.0, VAL_VOLTS, None)
check(lib.DAQmxWriteAnalogScalarF64(ao, 1, 1.0, 2.0, None) == 0, "ao0 = 2 V")
check(scalar_of(rget, c_uint32, t, READ_NUM_CHANS) == (0, 2), "Read.NumChans")
check(string_of(rget, t, 0x1823) == (0, "Dev1/ai0, Dev1/ai1"), "Read.ChannelsToRead: all (NI's task.read() asks)")
expect_error(rget(ao, READ_NUM_CHANS, ctypes.byref(c_uint32())), -200457, "a read attribute of an output task")
check(scalar_of(get, c_double, t, b"Dev1/ai0:1", AI_MAX) == (0, 10.0), "a channel range as NI's package names it")
check(set_(t, b"Dev1/ai0:1", CHAN_DESCR, b"both") == 0 and string_of(get, t, b"Dev1/ai1", CHAN_DESCR) == (0, "both"),
      "a set on a channel range reaches every channel in it")
expect_error(get(t, b",", AI_MAX, ctypes.byref(c_double())), -200087, "a list naming no channel")
nameless = TaskHandle()
lib.DAQmxCreateTask(b"names", ctypes.byref(nameless))
expect_error(lib.DAQmxCreateAIVoltageChan(nameless, b"Dev1/ai0:1", b"a,b,c", VAL_RSE, -10.0, 10.0, VAL_VOLTS, None),
             E_INVALID_VALUE, "3 names for 2 channels", "one name per channel")
lib.DAQmxClearTask(nameless)
check(scalar_of(rget, c_uint32, t, READ_RAW_WIDTH) == (0, 2), "Read.RawDataWidth 2 bytes")
check(rset(t, READ_AUTO_START, c_uint32(0)) == 0, "Read.AutoStart false")
buf, n = (c_double * 200)(), c_int32()
expect_error(lib.DAQmxReadAnalogF64(t, 10, 10.0, 1, buf, 200, ctypes.byref(n), None), E_AUTOSTART,
             "a read of a stopped task without auto start")
lib.DAQmxResetReadAttribute(t, READ_AUTO_START)
check(lib.DAQmxStartTask(t) == 0, "start the clocked task")
check(lib.DAQmxReadAnalogF64(t, 5, 10.0, 1, buf, 200, ctypes.byref(n), None) == 0, "5 scans")
st = lib.DAQmxReadAnalogF64(t, 100, 0.02, 1, buf, 200, ctypes.byref(n), None)
check(st == -200284, f"100 scans at 1 kS/s in 0.02 s: not yet acquired ({st})")
check(scalar_of(rget, c_uint64, t, READ_CURR_POS) == (0, 5), "a read that timed out takes nothing")
check(lib.DAQmxReadAnalogF64(t, 45, 10.0, 1, buf, 200, ctypes.byref(n), None) == 0, "45 scans more")
check(scalar_of(tget, c_int32, t, SAMP_TIMING_TYPE)[0] == 0, "timing readable while running")
check(all(abs(buf[2 * i + 1] - 2.0) < 1e-3 for i in range(45)), "ai1 reads 2 V")
check(scalar_of(rget, c_uint64, t, READ_CURR_POS) == (0, 50), "Read.CurrReadPos 50")
check(rset(t, READ_OFFSET, c_int32(30)) == 0, "Read.Offset 30 from the current position")
check(lib.DAQmxReadAnalogF64(t, 1, 10.0, 1, buf, 200, ctypes.byref(n), None) == 0, "read one, 30 on")
check(scalar_of(rget, c_uint64, t, READ_CURR_POS) == (0, 81), "the read skipped 30: position 81")
lib.DAQmxResetReadAttribute(t, READ_OFFSET)
check(lib.DAQmxWriteAnalogScalarF64(ao, 1, 1.0, 3.0, None) == 0, "ao0 = 3 V")
time.sleep(0.1)  # the acquisition goes on: ~100 scans at 1 kS/s (virtual time: exactly)
st, total = scalar_of(rget, c_uint64, t, READ_TOTAL)
check(st == 0 and total >= 81 + 90, f"Read.TotalSampPerChanAcquired {total}")
check(scalar_of(rget, c_uint32, t, READ_AVAIL)[1] >= 90, "Read.AvailSampPerChan")
check(rset(t, READ_RELATIVE_TO, c_int32(VAL_MOST_RECENT)) == 0 and rset(t, READ_OFFSET, c_int32(-1)) == 0,
      "Read.RelativeTo MostRecentSamp, Offset -1")
check(lib.DAQmxReadAnalogF64(t, 1, 10.0, 1, buf, 200, ctypes.byref(n), None) == 0 and n.value == 1,
      "read the most recent scan")
check(abs(buf[1] - 3.0) < 1e-3, f"the most recent scan has the new 3 V (not the 2 V at the old position): {buf[1]}")
st, pos = scalar_of(rget, c_uint64, t, READ_CURR_POS)
st2, total2 = scalar_of(rget, c_uint64, t, READ_TOTAL)
# (wall-clock time: scans may arrive between the two property reads)
check(total <= pos <= total2, f"the position is now the newest: {pos}, acquired {total} .. {total2}")
st, again = lib.DAQmxReadAnalogF64(t, 1, 10.0, 1, buf, 200, ctypes.byref(n), None), buf[1]
check(st == 0 and abs(again - 3.0) < 1e-3, "the most recent scan can be read again (the buffer keeps it)")
check(rset(t, READ_RELATIVE_TO, c_int32(VAL_FIRST_SAMPLE)) == 0 and rset(t, READ_OFFSET, c_int32(0)) == 0,
      "Read.RelativeTo FirstSample")
check(lib.DAQmxReadAnalogF64(t, 1, 10.0, 1, buf, 200, ctypes.byref(n), None) == 0 and abs(buf[1] - 2.0) < 1e-3,
      "the first scan is still in the 2000-scan buffer: 2 V")
check(rset(t, READ_RELATIVE_TO, c_int32(VAL_CURR_READ_POS)) == 0 and rset(t, READ_OFFSET, c_int32(-5000)) == 0,
      "5000 scans back")
expect_error(lib.DAQmxReadAnalogF64(t, 1, 10.0, 1, buf, 200, ctypes.byref(n), None), E_NO_LONGER,
             "a scan before the buffer", "no longer available")
lib.DAQmxResetReadAttribute(t, READ_OFFSET)
expect_error(rset(t, READ_OVERWRITE, c_int32(VAL_OVERWRITE)), E_INVALID_VALUE, "overwrite mode",
             "DoNotOverwrite")
check(rset(t, READ_WAIT_MODE, c_int32(VAL_POLL)) == 0 and scalar_of(rget, c_int32, t, READ_WAIT_MODE) == (0, VAL_POLL),
      "Read.WaitMode kept")
check(lib.DAQmxResetReadAttribute(t, READ_RELATIVE_TO) == 0
      and scalar_of(rget, c_int32, t, READ_RELATIVE_TO) == (0, VAL_CURR_READ_POS), "reset Read.RelativeTo")
check(scalar_of(task, c_uint32, t, TASK_COMPLETE) == (0, 0), "a running continuous task is not complete")
lib.DAQmxStopTask(t)
check(lib.DAQmxResetTimingAttribute(t, SAMP_TIMING_TYPE) == 0
      and scalar_of(tget, c_int32, t, SAMP_TIMING_TYPE) == (0, VAL_ON_DEMAND), "reset to on demand")

# --- write ---
wget = lib.DAQmxGetWriteAttribute
check(scalar_of(wget, c_uint32, ao, WRITE_NUM_CHANS) == (0, 1), "Write.NumChans")
check(scalar_of(wget, c_uint32, ao, WRITE_RAW_WIDTH) == (0, 2), "Write.RawDataWidth")
expect_error(wget(ao, WRITE_TOTAL_GENERATED, ctypes.byref(c_uint64())), E_NOT_OUTPUT_BUFFERED,
             "generated samples of an on-demand task")
check(scalar_of(get, c_double, ao, b"", AO_MAX) == (0, 10.0), "AO.Max")
expect_error(set_(ao, b"", AO_MAX, c_double(5.0)), E_RUNNING, "AO.Max of a running task")
lib.DAQmxStopTask(ao)
expect_error(set_(ao, b"", AO_MAX, c_double(11.0)), E_INVALID_VALUE, "AO.Max 11 V", "-10 .. 10 V")
lib.DAQmxWriteAnalogScalarF64(ao, 1, 1.0, 0.0, None)

# --- counters ---
ci = TaskHandle()
lib.DAQmxCreateTask(b"enc", ctypes.byref(ci))
check(lib.DAQmxCreateCIAngEncoderChan(ci, b"Dev1/ctr0", b"", VAL_X4, 0, 0.0, 10040, VAL_DEGREES, 2000,
                                      0.0, None) == 0, "angular encoder on ctr0")
check(scalar_of(get, c_int32, ci, b"", CI_DECODING) == (0, VAL_X4), "CI.Encoder.DecodingType X4")
check(set_(ci, b"", CI_DECODING, c_int32(VAL_X2)) == 0 and scalar_of(get, c_int32, ci, b"", CI_DECODING) == (0, VAL_X2),
      "set X2")
check(scalar_of(get, c_uint32, ci, b"", CI_PULSES_PER_REV) == (0, 2000), "CI.AngEncoder.PulsesPerRev")
expect_error(get(ci, b"", 0x0911, ctypes.byref(c_double())), E_NOT_SUPPORTED,
             "a linear encoder's attribute of an angular encoder", "angular encoder")
check(string_of(get, ci, b"", CI_A_TERM) == (0, "/Dev1/PFI8"), "ctr0's A on PFI8")
check(set_(ci, b"", CI_A_TERM, b"/Dev1/PFI3") == 0 and string_of(get, ci, b"", CI_A_TERM) == (0, "/Dev1/PFI3"),
      "move A to PFI3")
check(reset(ci, b"", CI_A_TERM) == 0 and string_of(get, ci, b"", CI_A_TERM) == (0, "/Dev1/PFI8"), "reset A")
# A and B exchanged (the encoder's A on PFI8, B on PFI10 wired the other way round): the
# shaft, turning forward at 1 rad/s (ao0 = 1 V into its integrator), counts backwards.
check(set_(ci, b"", CI_A_TERM, b"/Dev1/PFI10") == 0 and set_(ci, b"", 0x219E, b"/Dev1/PFI8") == 0,
      "A and B exchanged")
angle0, angle1 = c_double(), c_double()
lib.DAQmxWriteAnalogScalarF64(ao, 1, 1.0, 1.0, None)
check(lib.DAQmxReadCounterScalarF64(ci, 10.0, ctypes.byref(angle0), None) == 0, "read the swapped counter")
t0 = time.monotonic()
time.sleep(0.5)
lib.DAQmxReadCounterScalarF64(ci, 10.0, ctypes.byref(angle1), None)
dt = time.monotonic() - t0
lib.DAQmxWriteAnalogScalarF64(ao, 1, 1.0, 0.0, None)
check(abs((angle1.value - angle0.value) + dt * 180 / 3.141592653589793) < 3.0,
      f"counts backwards: {angle1.value - angle0.value:.2f} deg in {dt:.3f} s (forward {dt * 57.2958:.2f})")
lib.DAQmxStopTask(ci)
lib.DAQmxResetChanAttribute(ci, b"", CI_A_TERM)
lib.DAQmxResetChanAttribute(ci, b"", 0x219E)

# --- the line forms of digital I/O, and the Ex form of a counter read ---
do, di, dl = TaskHandle(), TaskHandle(), TaskHandle()
lib.DAQmxCreateTask(b"do", ctypes.byref(do))
lib.DAQmxCreateTask(b"di", ctypes.byref(di))
lib.DAQmxCreateTask(b"dl", ctypes.byref(dl))
check(lib.DAQmxCreateDOChan(do, b"Dev1/port0/line0:3", b"", 1) == 0, "DO lines 0-3, one channel")
check(lib.DAQmxCreateDIChan(di, b"Dev1/port0/line0:3", b"", 1) == 0, "DI lines 0-3, one channel")
check(lib.DAQmxCreateDIChan(dl, b"Dev1/port0/line0:1", b"", 0) == 0, "DI lines 0-1, a channel each")
hi = TaskHandle()
lib.DAQmxCreateTask(b"hi", ctypes.byref(hi))
check(lib.DAQmxCreateDOChan(hi, b"Dev1/port0/line4:7", b"", 1) == 0, "DO lines 4-7")
check(lib.DAQmxWriteDigitalLines(hi, 1, 1, 10.0, 0, (ctypes.c_uint8 * 4)(1, 1, 0, 1), None, None) == 0,
      "lines 4, 5, 7 high")
port = TaskHandle()
lib.DAQmxCreateTask(b"port", ctypes.byref(port))
lib.DAQmxCreateDIChan(port, b"Dev1/port0", b"", 1)
check(lib.DAQmxReadDigitalU32(port, 1, 10.0, 0, word := (c_uint32 * 1)(), 1, ctypes.byref(c_int32()), None) == 0
      and word[0] & 0xF0 == 0xB0, f"they are bits 4, 5, 7 of the port: {word[0]:#x}")
check(scalar_of(rget, c_uint32, port, 0x217C) == (0, 8), "Read.DigitalLines.NumBooleansPerChan")
lib.DAQmxClearTask(hi)
lib.DAQmxClearTask(port)
lines, wrote = (ctypes.c_uint8 * 4)(1, 0, 1, 1), c_int32()
check(lib.DAQmxWriteDigitalLines(do, 1, 1, 10.0, 0, lines, ctypes.byref(wrote), None) == 0 and wrote.value == 1,
      "DAQmxWriteDigitalLines 1, 0, 1, 1")
got, nread, nbytes = (ctypes.c_uint8 * 8)(), c_int32(), c_int32()
check(lib.DAQmxReadDigitalLines(di, 1, 10.0, 0, got, 8, ctypes.byref(nread), ctypes.byref(nbytes), None) == 0
      and list(got)[:4] == [1, 0, 1, 1] and nbytes.value == 4 and nread.value == 1,
      f"DAQmxReadDigitalLines reads them back: {list(got)} ({nbytes.value} bytes a sample)")
word = (c_uint32 * 1)()
check(lib.DAQmxReadDigitalU32(di, 1, 10.0, 0, word, 1, ctypes.byref(nread), None) == 0 and word[0] == 0b1101,
      f"the same as a port word: {word[0]:#b}")
check(lib.DAQmxReadDigitalLines(dl, 1, 10.0, 0, got, 8, ctypes.byref(nread), ctypes.byref(nbytes), None) == 0
      and list(got)[:2] == [1, 0] and nbytes.value == 1, f"a channel per line: one byte a sample: {list(got)} {nbytes.value} {nread.value}")
ex, plain = (c_double * 1)(), c_double()
check(lib.DAQmxReadCounterF64Ex(ci, 1, 10.0, 0, ex, 1, ctypes.byref(nread), None) == 0
      and lib.DAQmxReadCounterScalarF64(ci, 10.0, ctypes.byref(plain), None) == 0
      and abs(ex[0] - plain.value) < 1e-9, f"DAQmxReadCounterF64Ex {ex[0]} as DAQmxReadCounterScalarF64 {plain.value}")
for h in (do, di, dl):
    lib.DAQmxClearTask(h)

msg = ctypes.create_string_buffer(256)
lib.DAQmxGetErrorString(E_CANNOT_SET, msg, 256)
check(msg.value == b"Specified property cannot be set.", f"error string {msg.value!r}")
for h in (t, ao, ci):
    lib.DAQmxClearTask(h)
print(f"{checks} checks, {failed} failed")
sys.exit(1 if failed else 0)
