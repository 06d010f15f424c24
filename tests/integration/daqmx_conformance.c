/* SPDX-License-Identifier: MIT
 * NI-DAQmx conformance of the drop-in libnidaqmx.so.1 against `hil serve scenarios/daq_bench.toml`
 * (docs/references/devices.md §3.3-3.5): every function a control loop uses, its status codes for
 * bad arguments, extended messages naming the item, auto-start, finite reads of exactly N samples,
 * fill modes, hardware-timed single-point pacing with isLate. Prints one line per check and
 * exits non-zero if any failed. Includes only libc and NIDAQmx.h. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "NIDAQmx.h"

static int g_failed = 0, g_checks = 0;

#define EXPECT(cond, ...)                                    \
  do {                                                       \
    ++g_checks;                                              \
    if (!(cond)) {                                           \
      ++g_failed;                                            \
      printf("FAIL %s:%d: %s: ", __FILE__, __LINE__, #cond); \
      printf(__VA_ARGS__);                                   \
      printf("\n");                                          \
    }                                                        \
  } while (0)

#define OK(call)                                                    \
  do {                                                              \
    int32 st_ = (call);                                             \
    char info_[1024] = "";                                          \
    if (st_ < 0) DAQmxGetExtendedErrorInfo(info_, sizeof info_);    \
    EXPECT(st_ >= 0, "%s returned %d: %s", #call, (int)st_, info_); \
  } while (0)

static const char* extended(void) {
  static char buf[2048];
  DAQmxGetExtendedErrorInfo(buf, sizeof buf);
  return buf;
}

static double mono(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void sleep_s(double s) {
  struct timespec ts = {(time_t)s, (long)((s - (time_t)s) * 1e9)};
  nanosleep(&ts, NULL);
}

static void test_system_and_devices(void) {
  char names[64];
  int32 need = DAQmxGetSysDevNames(NULL, 0);
  EXPECT(need == (int32)strlen("Dev1, Dev2") + 1, "size query returned %d", (int)need);
  OK(DAQmxGetSysDevNames(names, sizeof names));
  EXPECT(strcmp(names, "Dev1, Dev2") == 0, "device names \"%s\"", names);
  char small[4];
  EXPECT(DAQmxGetSysDevNames(small, sizeof small) == DAQmxWarningCAPIStringTruncatedToFitBuffer,
         "truncation warning");
  EXPECT(strcmp(small, "Dev") == 0, "truncated to \"%s\"", small);
  char type[32];
  OK(DAQmxGetDevProductType("Dev2", type, sizeof type));
  EXPECT(strcmp(type, "PCI-6221") == 0, "product type \"%s\"", type);
  int32 category = 0;
  OK(DAQmxGetDevProductCategory("Dev1", &category));
  EXPECT(category == DAQmx_Val_MSeriesDAQ, "category %d", (int)category);
  uInt32 serial = 0, num = 0, major = 0, minor = 0, update = 0;
  OK(DAQmxGetDevSerialNum("Dev1", &serial));
  EXPECT(serial == 0x01A2B3C4u, "serial %x", serial);
  OK(DAQmxGetDevProductNum("Dev1", &num));
  EXPECT(num == 0x70AF, "product number %x", num);
  OK(DAQmxGetSysNIDAQMajorVersion(&major));
  OK(DAQmxGetSysNIDAQMinorVersion(&minor));
  OK(DAQmxGetSysNIDAQUpdateVersion(&update));
  EXPECT(major == 25 && minor == 5 && update == 0, "driver version %u.%u.%u", major, minor, update);
  char chans[512];
  OK(DAQmxGetDevAOPhysicalChans("Dev1", chans, sizeof chans));
  EXPECT(strcmp(chans, "Dev1/ao0, Dev1/ao1") == 0, "AO channels \"%s\"", chans);
  OK(DAQmxGetDevCIPhysicalChans("Dev2", chans, sizeof chans));
  EXPECT(strcmp(chans, "Dev2/ctr0, Dev2/ctr1") == 0, "CI channels \"%s\"", chans);
  OK(DAQmxGetDevAIPhysicalChans("Dev1", chans, sizeof chans));
  EXPECT(strstr(chans, "Dev1/ai15") != NULL && strstr(chans, "Dev1/ai16") == NULL,
         "AI channels \"%s\"", chans);
  EXPECT(DAQmxGetDevProductType("Dev7", type, sizeof type) == DAQmxErrorInvalidDeviceID,
         "unknown device");
  EXPECT(strstr(extended(), "Dev7") != NULL, "message names the device: %s", extended());
}

static void test_error_strings(void) {
  int32 need = DAQmxGetErrorString(DAQmxErrorInvalidTask, NULL, 0);
  char buf[256];
  EXPECT(need > 10, "size query %d", (int)need);
  OK(DAQmxGetErrorString(DAQmxErrorInvalidTask, buf, sizeof buf));
  EXPECT((int32)strlen(buf) + 1 == need && strstr(buf, "invalid") != NULL, "text \"%s\"", buf);
  char tiny[5];
  EXPECT(DAQmxGetErrorString(DAQmxErrorInvalidTask, tiny, sizeof tiny) ==
             DAQmxWarningCAPIStringTruncatedToFitBuffer,
         "truncation");
  OK(DAQmxGetErrorString(0, buf, sizeof buf));
  EXPECT(strcmp(buf, "No error.") == 0, "success text \"%s\"", buf);
}

static void test_task_life_cycle(void) {
  TaskHandle a = 0, b = 0;
  OK(DAQmxCreateTask("conformance", &a));
  EXPECT(DAQmxCreateTask("conformance", &b) == DAQmxErrorDuplicateTask, "duplicate name");
  char name[64];
  OK(DAQmxGetTaskName(a, name, sizeof name));
  EXPECT(strcmp(name, "conformance") == 0, "task name \"%s\"", name);
  EXPECT(DAQmxStartTask(a) == DAQmxErrorCanNotPerformOpWhenNoChansInTask, "start with no channels");
  EXPECT(DAQmxTaskControl(a, DAQmx_Val_Task_Verify) == DAQmxErrorCanNotPerformOpWhenNoChansInTask,
         "verify");
  OK(DAQmxCreateAIVoltageChan(a, "Dev1/ai0:1", "ref, loop", DAQmx_Val_RSE, -2.0, 2.0,
                              DAQmx_Val_Volts, NULL));
  uInt32 n = 0;
  OK(DAQmxGetTaskNumChans(a, &n));
  EXPECT(n == 2, "%u channels", n);
  char chans[128];
  OK(DAQmxGetTaskChannels(a, chans, sizeof chans));
  EXPECT(strcmp(chans, "ref, loop") == 0, "channels \"%s\"", chans);
  int32 type = 0;
  OK(DAQmxGetChanType(a, "loop", &type));
  EXPECT(type == DAQmx_Val_AI, "channel type %d", (int)type);
  OK(DAQmxGetPhysicalChanName(a, "loop", chans, sizeof chans));
  EXPECT(strcmp(chans, "Dev1/ai1") == 0, "physical \"%s\"", chans);
  double hi = 0, lo = 0;
  OK(DAQmxGetAIRngHigh(a, "ref", &hi));
  OK(DAQmxGetAIRngLow(a, "ref", &lo));
  EXPECT(hi == 5.0 && lo == -5.0, "range %g..%g (smallest covering ±2 V)", lo, hi);
  OK(DAQmxGetTaskDevices(a, chans, sizeof chans));
  EXPECT(strcmp(chans, "Dev1") == 0, "devices \"%s\"", chans);
  bool32 done = 0;
  OK(DAQmxIsTaskDone(a, &done));
  EXPECT(done == 1, "a task that is not running is done");
  OK(DAQmxTaskControl(a, DAQmx_Val_Task_Commit));
  OK(DAQmxTaskControl(a, DAQmx_Val_Task_Start));
  OK(DAQmxIsTaskDone(a, &done));
  EXPECT(done == 0, "a running on-demand task is not done");
  OK(DAQmxStopTask(a));
  OK(DAQmxClearTask(a));
  EXPECT(DAQmxStartTask(a) == DAQmxErrorInvalidTask, "start after clear");
  EXPECT(DAQmxClearTask(a) == DAQmxErrorInvalidTask, "clear twice");
  double v = 0;
  EXPECT(DAQmxReadAnalogScalarF64(a, 1.0, &v, NULL) == DAQmxErrorInvalidTask, "read after clear");
  EXPECT(strstr(extended(), "DAQmxReadAnalogScalarF64") != NULL, "extended info names the call: %s",
         extended());
  EXPECT(DAQmxCreateTask("x", NULL) == DAQmxErrorNULLPtrForC_Api, "NULL handle pointer");
}

static void test_channel_errors(void) {
  TaskHandle t = 0;
  OK(DAQmxCreateTask("", &t));
  EXPECT(DAQmxCreateAIVoltageChan(t, "Dev1/ai16", "", DAQmx_Val_RSE, -10, 10, DAQmx_Val_Volts,
                                  NULL) == DAQmxErrorPhysicalChanDoesNotExist,
         "ai16");
  EXPECT(strstr(extended(), "Dev1/ai16") != NULL, "names the channel: %s", extended());
  EXPECT(DAQmxCreateAIVoltageChan(t, "Dev1/ai8", "", DAQmx_Val_Diff, -10, 10, DAQmx_Val_Volts,
                                  NULL) == DAQmxErrorPhysicalChanDoesNotExist,
         "ai8 in DIFF (pairs are ai0..7)");
  EXPECT(DAQmxCreateAIVoltageChan(t, "Dev3/ai0", "", DAQmx_Val_RSE, -10, 10, DAQmx_Val_Volts,
                                  NULL) == DAQmxErrorInvalidDeviceID,
         "unknown device");
  EXPECT(DAQmxCreateAIVoltageChan(t, "Dev1/ai0", "", DAQmx_Val_RSE, -12, 12, DAQmx_Val_Volts,
                                  NULL) == DAQmxErrorInvalidAttributeValue,
         "±12 V is beyond the board's ranges");
  EXPECT(strstr(extended(), "Dev1/ai0") != NULL && strstr(extended(), "-12") != NULL,
         "names channel and value: %s", extended());
  EXPECT(DAQmxCreateAIVoltageChan(t, "Dev1/ai0", "", DAQmx_Val_RSE, 1, 1, DAQmx_Val_Volts, NULL) ==
             DAQmxErrorMinNotLessThanMax,
         "min == max");
  EXPECT(DAQmxCreateAIVoltageChan(t, "Dev1/aix", "", DAQmx_Val_RSE, -1, 1, DAQmx_Val_Volts, NULL) ==
             DAQmxErrorInvalidSyntaxForPhysicalChannelRange,
         "bad syntax");
  EXPECT(DAQmxCreateAOVoltageChan(t, "Dev1/ao0", "", 0, 12, DAQmx_Val_Volts, NULL) ==
             DAQmxErrorInvalidAttributeValue,
         "AO beyond ±10 V");
  EXPECT(DAQmxCreateAOVoltageChan(t, "Dev1/ao2", "", 0, 5, DAQmx_Val_Volts, NULL) ==
             DAQmxErrorPhysicalChanDoesNotExist,
         "ao2");
  EXPECT(DAQmxCreateCIAngEncoderChan(t, "Dev1/ctr2", "", DAQmx_Val_X4, 0, 0, DAQmx_Val_AHighBHigh,
                                     DAQmx_Val_Radians, 2000, 0,
                                     NULL) == DAQmxErrorPhysicalChanDoesNotExist,
         "ctr2");
  EXPECT(DAQmxCreateCIAngEncoderChan(t, "Dev1/ctr0", "", 12345, 0, 0, DAQmx_Val_AHighBHigh,
                                     DAQmx_Val_Radians, 2000, 0,
                                     NULL) == DAQmxErrorInvalidAttributeValue,
         "bad decoding type");
  OK(DAQmxCreateAIVoltageChan(t, "Dev1/ai0", "", DAQmx_Val_RSE, -10, 10, DAQmx_Val_Volts, NULL));
  EXPECT(DAQmxCreateAOVoltageChan(t, "Dev1/ao0", "", 0, 5, DAQmx_Val_Volts, NULL) ==
             DAQmxErrorMultiChanTypesInTask,
         "AI and AO in one task");
  EXPECT(DAQmxCreateAIVoltageChan(t, "Dev2/ai0", "", DAQmx_Val_RSE, -10, 10, DAQmx_Val_Volts,
                                  NULL) == DAQmxErrorMultiDevsInTask,
         "two devices in one task");
  bool32 late = 0;
  EXPECT(DAQmxWaitForNextSampleClock(t, 1.0, &late) == DAQmxErrorAttributeNotSupportedInTaskContext,
         "wait on an on-demand task");
  EXPECT(DAQmxCfgSampClkTiming(t, "", 1000, DAQmx_Val_Rising, 4242, 10) ==
             DAQmxErrorInvalidAttributeValue,
         "bad mode");
  OK(DAQmxClearTask(t));
}

static void test_analog(void) {
  TaskHandle ai = 0, ao = 0;
  OK(DAQmxCreateTask("ai", &ai));
  OK(DAQmxCreateTask("ao", &ao));
  OK(DAQmxCreateAOVoltageChan(ao, "Dev1/ao0", "", -10, 10, DAQmx_Val_Volts, NULL));
  OK(DAQmxCreateAIVoltageChan(ai, "Dev1/ai0", "", DAQmx_Val_RSE, -2, 2, DAQmx_Val_Volts, NULL));
  /* On demand, auto-started by the read: 1.2345 V on the ±5 V range is 8090.5 LSB of
   * 152.588 µV, so the reading is within half an LSB and a whole number of LSBs. */
  double v = 0;
  OK(DAQmxReadAnalogScalarF64(ai, 1.0, &v, NULL));
  const double lsb5 = 10.0 / 65536.0;
  EXPECT(fabs(v - 1.2345) <= lsb5 / 2 + 1e-12, "ai0 = %.7f V", v);
  EXPECT(fabs(v / lsb5 - floor(v / lsb5 + 0.5)) < 1e-9, "a whole number of LSBs: %.4f", v / lsb5);
  OK(DAQmxWriteAnalogScalarF64(ao, 1, 1.0, 0.0, NULL));
  OK(DAQmxClearTask(ai));
  /* Differential: ai0 − ai8 = 1.0 V on ±1 V saturates at the top code. */
  OK(DAQmxCreateTask("diff", &ai));
  OK(DAQmxCreateAIVoltageChan(ai, "Dev1/ai0", "", DAQmx_Val_Diff, -1, 1, DAQmx_Val_Volts, NULL));
  OK(DAQmxReadAnalogScalarF64(ai, 1.0, &v, NULL));
  EXPECT(fabs(v - 32767 * 2.0 / 65536.0) < 1e-12, "diff ai0-ai8 on ±1 V = %.7f (clipped)", v);
  OK(DAQmxClearTask(ai));
  /* Loopback through AO: 2.5 V written, read back on ai1 (±10 V range): one DAC code, one ADC code.
   */
  OK(DAQmxCreateTask("loop", &ai));
  OK(DAQmxCreateAIVoltageChan(ai, "Dev1/ai0:1", "", DAQmx_Val_RSE, -10, 10, DAQmx_Val_Volts, NULL));
  OK(DAQmxWriteAnalogScalarF64(ao, 0, 1.0, 2.5, NULL));
  sleep_s(0.002); /* let the World's plant take a step with the new input */
  double scan[2] = {0, 0};
  int32 read = 0;
  OK(DAQmxReadAnalogF64(ai, 1, 1.0, DAQmx_Val_GroupByScanNumber, scan, 2, &read, NULL));
  EXPECT(read == 1 && fabs(scan[1] - 2.5) < 1e-12, "loopback %.7f V (read %d)", scan[1], (int)read);
  EXPECT(DAQmxReadAnalogScalarF64(ai, 1.0, &v, NULL) == DAQmxErrorOneChanReadForMultiChanTask,
         "scalar on 2 channels");
  EXPECT(DAQmxReadAnalogF64(ai, 1, 1.0, 0, NULL, 2, &read, NULL) == DAQmxErrorNULLPtrForC_Api,
         "NULL array");
  EXPECT(DAQmxWriteAnalogScalarF64(ao, 0, 1.0, 11.0, NULL) == DAQmxErrorInvalidAttributeValue,
         "write beyond range");
  OK(DAQmxClearTask(ai));
  OK(DAQmxWriteAnalogScalarF64(ao, 0, 1.0, 0.0, NULL));
  OK(DAQmxClearTask(ao));
}

static void test_finite_and_continuous(void) {
  TaskHandle t = 0;
  OK(DAQmxCreateTask("finite", &t));
  OK(DAQmxCreateAIVoltageChan(t, "Dev1/ai0:1", "", DAQmx_Val_RSE, -10, 10, DAQmx_Val_Volts, NULL));
  OK(DAQmxCfgSampClkTiming(t, NULL, 1000.0, DAQmx_Val_Rising, DAQmx_Val_FiniteSamps, 50));
  double rate = 0;
  int32 mode = 0, timing = 0;
  uInt64 per = 0;
  OK(DAQmxGetSampClkRate(t, &rate));
  OK(DAQmxGetSampQuantSampMode(t, &mode));
  OK(DAQmxGetSampTimingType(t, &timing));
  OK(DAQmxGetSampQuantSampPerChan(t, &per));
  EXPECT(
      rate == 1000.0 && mode == DAQmx_Val_FiniteSamps && timing == DAQmx_Val_SampClk && per == 50,
      "timing props");
  double data[200];
  int32 read = 0;
  /* Auto = all requested samples of a finite task; the read auto-starts and waits for them. */
  const double t0 = mono();
  OK(DAQmxReadAnalogF64(t, DAQmx_Val_Auto, 2.0, DAQmx_Val_GroupByChannel, data, 200, &read, NULL));
  EXPECT(read == 50, "finite read returned %d samples per channel", (int)read);
  EXPECT(mono() - t0 >= 0.049, "50 samples at 1 kHz cannot arrive in %.4f s", mono() - t0);
  int all_ref = 1;
  for (int i = 0; i < 50; ++i)
    all_ref &= fabs(data[i] - 1.2345) < 20.0 / 65536.0; /* channel 0 first */
  EXPECT(all_ref, "GroupByChannel puts ai0's 50 samples first");
  bool32 done = 0;
  OK(DAQmxIsTaskDone(t, &done));
  EXPECT(done == 1, "done after all samples were read");
  /* Interleaved: ai0, ai1, ai0, ... */
  OK(DAQmxCfgSampClkTiming(t, "", 2000.0, DAQmx_Val_Rising, DAQmx_Val_FiniteSamps, 10));
  OK(DAQmxStartTask(t));
  OK(DAQmxReadAnalogF64(t, 10, 2.0, DAQmx_Val_GroupByScanNumber, data, 200, &read, NULL));
  EXPECT(read == 10 && fabs(data[0] - 1.2345) < 1e-3 && fabs(data[2] - 1.2345) < 1e-3 &&
             fabs(data[1]) < 1e-3,
         "GroupByScanNumber interleaves (%g %g %g)", data[0], data[1], data[2]);
  EXPECT(DAQmxReadAnalogF64(t, 1, 0.5, 0, data, 200, &read, NULL) ==
             DAQmxErrorSamplesWillNeverBeAvailable,
         "reading past the end of a finite acquisition");
  OK(DAQmxStopTask(t));
  /* Timeout: 100 samples at 100 Hz cannot be there after 0.05 s. */
  OK(DAQmxCfgSampClkTiming(t, "", 100.0, DAQmx_Val_Rising, DAQmx_Val_FiniteSamps, 100));
  EXPECT(DAQmxReadAnalogF64(t, 100, 0.05, 0, data, 200, &read, NULL) ==
             DAQmxErrorSamplesNotYetAvailable,
         "read past its timeout");
  EXPECT(strstr(extended(), "finite") != NULL, "message names the task: %s", extended());
  OK(DAQmxStopTask(t));
  /* Arguments outside what NI documents: numSampsPerChan is -1 (Auto) or >= 0; a timeout is
     -1 (wait for ever) or >= 0 seconds. Refused before anything is read. */
  EXPECT(
      DAQmxReadAnalogF64(t, -5, 1.0, 0, data, 200, &read, NULL) == DAQmxErrorInvalidAttributeValue,
      "numSampsPerChan -5");
  EXPECT(strstr(extended(), "numSampsPerChan") != NULL, "message names numSampsPerChan: %s",
         extended());
  EXPECT(
      DAQmxReadAnalogF64(t, 10, -2.0, 0, data, 200, &read, NULL) == DAQmxErrorInvalidAttributeValue,
      "timeout -2");
  EXPECT(
      DAQmxReadAnalogF64(t, 10, NAN, 0, data, 200, &read, NULL) == DAQmxErrorInvalidAttributeValue,
      "timeout NaN");
  EXPECT(strstr(extended(), "timeout") != NULL, "message names the timeout: %s", extended());
  EXPECT(DAQmxWaitUntilTaskDone(t, -3.0) == DAQmxErrorInvalidAttributeValue, "timeToWait -3");
  EXPECT(DAQmxCfgSampClkTiming(t, "", NAN, DAQmx_Val_Rising, DAQmx_Val_FiniteSamps, 10) ==
             DAQmxErrorInvalidAttributeValue,
         "rate NaN");
  EXPECT(DAQmxCfgSampClkTiming(t, "", 250001.0, DAQmx_Val_Rising, DAQmx_Val_FiniteSamps, 10) ==
             DAQmxErrorInvalidAttributeValue,
         "rate above the PCI-6221's 250 kS/s");
  /* The slowest clock is 100 kHz / 2^32 = 2.3283064e-5 S/s: 1e-9 S/s is refused, 2.4e-5 taken. */
  EXPECT(DAQmxCfgSampClkTiming(t, "", 1e-9, DAQmx_Val_Rising, DAQmx_Val_FiniteSamps, 10) ==
             DAQmxErrorInvalidAttributeValue,
         "rate 1e-9 S/s, below the 100 kHz timebase / 2^32");
  EXPECT(strstr(extended(), "2.328306e-05") != NULL, "message gives the slowest rate: %s",
         extended());
  OK(DAQmxCfgSampClkTiming(t, "", 2.4e-5, DAQmx_Val_Rising, DAQmx_Val_FiniteSamps, 10));
  /* A timeout of 1e300 s is for ever, not an overflow: 10 samples at 1 kHz arrive. */
  OK(DAQmxCfgSampClkTiming(t, "", 1000.0, DAQmx_Val_Rising, DAQmx_Val_FiniteSamps, 10));
  OK(DAQmxReadAnalogF64(t, 10, 1e300, 0, data, 200, &read, NULL));
  EXPECT(read == 10, "a huge timeout waits for the samples: %d", (int)read);
  OK(DAQmxStopTask(t));
  /* Continuous, Auto = whatever is available now. */
  OK(DAQmxCfgSampClkTiming(t, "", 1000.0, DAQmx_Val_Rising, DAQmx_Val_ContSamps, 1000));
  OK(DAQmxStartTask(t));
  sleep_s(0.03);
  OK(DAQmxReadAnalogF64(t, DAQmx_Val_Auto, 0.0, 0, data, 200, &read, NULL));
  EXPECT(read >= 20 && read <= 100, "continuous read of what is available: %d", (int)read);
  OK(DAQmxClearTask(t));
}

static void test_hw_timed_single_point(void) {
  TaskHandle t = 0;
  OK(DAQmxCreateTask("hwtsp", &t));
  OK(DAQmxCreateAIVoltageChan(t, "Dev1/ai0", "", DAQmx_Val_RSE, -10, 10, DAQmx_Val_Volts, NULL));
  OK(DAQmxCfgSampClkTiming(t, "", 200.0, DAQmx_Val_Rising, DAQmx_Val_HWTimedSinglePoint, 1));
  OK(DAQmxStartTask(t));
  const double t0 = mono();
  int late_count = 0;
  for (int i = 0; i < 20; ++i) {
    bool32 late = 1;
    OK(DAQmxWaitForNextSampleClock(t, 1.0, &late));
    late_count += late != 0;
    double v = 0;
    OK(DAQmxReadAnalogScalarF64(t, 1.0, &v, NULL));
  }
  const double elapsed = mono() - t0;
  /* Each wait returns at an edge of the 5 ms clock: 20 edges take at least 19 periods. */
  EXPECT(elapsed >= 19 * 0.005 - 1e-4, "20 waits took %.4f s (< 19 periods)", elapsed);
  /* Overrun: work for 3 periods, then the next wait reports the missed clock at once. */
  sleep_s(0.015);
  bool32 late = 0;
  const double before = mono();
  OK(DAQmxWaitForNextSampleClock(t, 1.0, &late));
  EXPECT(late == 1, "isLate after a 15 ms overrun of a 5 ms period");
  EXPECT(mono() - before < 0.004, "a late wait returns without waiting for another edge");
  OK(DAQmxWaitForNextSampleClock(t, 1.0, &late));
  EXPECT(late == 0, "back on time after the overrun");
  printf("info: hwtsp 20 periods in %.4f s, %d late on a shared host\n", elapsed, late_count);
  OK(DAQmxClearTask(t));
}

static void test_counters(void) {
  TaskHandle ao = 0, ang = 0, raw = 0, other = 0;
  OK(DAQmxCreateTask("shaft", &ao));
  OK(DAQmxCreateAOVoltageChan(ao, "Dev1/ao0", "", -10, 10, DAQmx_Val_Volts, NULL));
  OK(DAQmxWriteAnalogScalarF64(ao, 1, 1.0, 0.0, NULL));
  OK(DAQmxCreateTask("angle", &ang));
  OK(DAQmxCreateCIAngEncoderChan(ang, "Dev1/ctr0", "", DAQmx_Val_X4, 0, 0, DAQmx_Val_AHighBHigh,
                                 DAQmx_Val_Degrees, 2000, 0.0, NULL));
  char term[32];
  OK(DAQmxGetCIEncoderAInputTerm(ang, "", term, sizeof term));
  EXPECT(strcmp(term, "/Dev1/PFI8") == 0, "ctr0 A on %s", term);
  OK(DAQmxGetCIEncoderBInputTerm(ang, "", term, sizeof term));
  EXPECT(strcmp(term, "/Dev1/PFI10") == 0, "ctr0 B on %s", term);
  OK(DAQmxGetCIEncoderZInputTerm(ang, "", term, sizeof term));
  EXPECT(strcmp(term, "/Dev1/PFI9") == 0, "ctr0 Z on %s", term);
  int32 decoding = 0;
  uInt32 ppr = 0;
  OK(DAQmxGetCIEncoderDecodingType(ang, "", &decoding));
  OK(DAQmxGetCIAngEncoderPulsesPerRev(ang, "", &ppr));
  EXPECT(decoding == DAQmx_Val_X4 && ppr == 2000, "encoder props");
  double a0 = 0, a1 = 0;
  OK(DAQmxReadCounterScalarF64(ang, 1.0, &a0, NULL)); /* auto-starts: counts from here */
  EXPECT(fabs(a0) < 1e-9, "a fresh incremental counter reads 0 (%g)", a0);
  /* Turn the shaft forward at 2 rad/s for ~50 ms, then stop. */
  OK(DAQmxWriteAnalogScalarF64(ao, 0, 1.0, 2.0, NULL));
  sleep_s(0.05);
  OK(DAQmxWriteAnalogScalarF64(ao, 0, 1.0, 0.0, NULL));
  sleep_s(0.005);
  OK(DAQmxReadCounterScalarF64(ang, 1.0, &a1, NULL));
  EXPECT(a1 > 2.0, "forward rotation counts up: %g deg", a1);
  EXPECT(fabs(a1 / (360.0 / 8000.0) - floor(a1 / (360.0 / 8000.0) + 0.5)) < 1e-6,
         "X4 resolution 0.045 deg");
  /* The same counter in raw ticks, through a second task, is refused while the first runs. */
  OK(DAQmxCreateTask("ticks", &raw));
  OK(DAQmxCreateCICountEdgesChan(raw, "Dev1/ctr0", "", DAQmx_Val_Rising, 0, DAQmx_Val_CountUp));
  EXPECT(DAQmxStartTask(raw) == DAQmxErrorPALResourceReserved, "counter reserved by another task");
  EXPECT(strstr(extended(), "Dev1/ctr0") != NULL, "names the counter: %s", extended());
  OK(DAQmxClearTask(raw));
  /* Backwards: the count goes below the start, U32 shows the 32-bit two's complement. */
  OK(DAQmxWriteAnalogScalarF64(ao, 0, 1.0, -4.0, NULL));
  sleep_s(0.05);
  OK(DAQmxWriteAnalogScalarF64(ao, 0, 1.0, 0.0, NULL));
  sleep_s(0.005);
  OK(DAQmxReadCounterScalarF64(ang, 1.0, &a1, NULL));
  EXPECT(a1 < -2.0, "reverse rotation counts down: %g deg", a1);
  OK(DAQmxClearTask(ang));
  OK(DAQmxCreateTask("u32", &raw));
  OK(DAQmxCreateCIAngEncoderChan(raw, "Dev1/ctr0", "", DAQmx_Val_X4, 0, 0, DAQmx_Val_AHighBHigh,
                                 DAQmx_Val_Ticks, 2000, 0.0, NULL));
  OK(DAQmxStartTask(raw));
  OK(DAQmxWriteAnalogScalarF64(ao, 0, 1.0, -2.0, NULL));
  sleep_s(0.03);
  OK(DAQmxWriteAnalogScalarF64(ao, 0, 1.0, 0.0, NULL));
  sleep_s(0.005);
  uInt32 u = 0;
  double f = 0;
  OK(DAQmxReadCounterScalarU32(raw, 1.0, &u, NULL));
  OK(DAQmxReadCounterScalarF64(raw, 1.0, &f, NULL));
  EXPECT(u > 0x80000000u && (double)(int32)u == f, "U32 %u wraps below zero; ticks %g", u, f);
  uInt32 buf[4];
  int32 read = 0;
  OK(DAQmxReadCounterU32(raw, 1, 1.0, buf, 4, &read, NULL));
  EXPECT(read == 1 && buf[0] == u, "array read of one on-demand sample");
  OK(DAQmxClearTask(raw));
  /* Hardware-timed counters need a sample clock source on M Series. */
  OK(DAQmxCreateTask("ctr_hw", &other));
  OK(DAQmxCreateCILinEncoderChan(other, "Dev1/ctr1", "", DAQmx_Val_X4, 0, 0, DAQmx_Val_AHighBHigh,
                                 DAQmx_Val_Meters, 8e-5, 0, NULL));
  OK(DAQmxCfgSampClkTiming(other, "", 200, DAQmx_Val_Rising, DAQmx_Val_HWTimedSinglePoint, 1));
  EXPECT(DAQmxStartTask(other) == DAQmxErrorExtSampClkSrcNotSpecified,
         "counter clock without a source");
  OK(DAQmxSetCIEncoderAInputTerm(other, "", "/Dev1/PFI3"));
  OK(DAQmxGetCIEncoderAInputTerm(other, "", term, sizeof term));
  EXPECT(strcmp(term, "/Dev1/PFI3") == 0, "terminal override %s", term);
  EXPECT(DAQmxSetCIEncoderAInputTerm(other, "", "/Dev1/PFI99") == DAQmxErrorInvalidAttributeValue,
         "PFI99");
  OK(DAQmxClearTask(other));
  OK(DAQmxClearTask(ao));
}

static void test_digital_and_reset(void) {
  TaskHandle dout = 0, din = 0, ao = 0;
  OK(DAQmxCreateTask("do", &dout));
  OK(DAQmxCreateDOChan(dout, "Dev2/port0/line0:3", "", DAQmx_Val_ChanForAllLines));
  OK(DAQmxCreateTask("di", &din));
  OK(DAQmxCreateDIChan(din, "Dev2/port0", "", DAQmx_Val_ChanForAllLines));
  OK(DAQmxStartTask(dout));
  uInt32 levels = 0;
  /* Lines 0-3 as one channel (ChanForAllLines): bit i of the value drives line i. */
  OK(DAQmxWriteDigitalScalarU32(dout, 1, 1.0, 0x5, NULL));
  OK(DAQmxReadDigitalScalarU32(din, 1.0, &levels, NULL));
  EXPECT(levels == 0x5, "port0 reads back the driven lines 0b0101 (%x)", levels);
  OK(DAQmxClearTask(dout));
  OK(DAQmxCreateTask("do_port", &dout));
  OK(DAQmxCreateDOChan(dout, "Dev2/port0", "", DAQmx_Val_ChanForAllLines));
  OK(DAQmxWriteDigitalScalarU32(dout, 1, 1.0, 0xA5, NULL));
  OK(DAQmxReadDigitalScalarU32(din, 1.0, &levels, NULL));
  EXPECT(levels == 0xA5, "port0 reads back 0x%x", levels);
  TaskHandle line = 0;
  OK(DAQmxCreateTask("di_line", &line));
  OK(DAQmxCreateDIChan(line, "Dev2/port0/line5", "", DAQmx_Val_ChanPerLine));
  OK(DAQmxReadDigitalScalarU32(line, 1.0, &levels, NULL));
  /* NI's integer format keeps a line in its bit of the port: line 5 reads as 0x20. */
  EXPECT(levels == 0x20, "line 5 of 0xA5 is high, in bit 5 (0x%x)", levels);
  OK(DAQmxClearTask(line));
  OK(DAQmxClearTask(dout));
  OK(DAQmxClearTask(din));
  /* Reset: outputs go to 0 V and the device's tasks stop. */
  OK(DAQmxCreateTask("ao_reset", &ao));
  OK(DAQmxCreateAOVoltageChan(ao, "Dev1/ao1", "", -10, 10, DAQmx_Val_Volts, NULL));
  OK(DAQmxWriteAnalogScalarF64(ao, 1, 1.0, 3.0, NULL));
  OK(DAQmxResetDevice("Dev1"));
  bool32 done = 0;
  OK(DAQmxIsTaskDone(ao, &done));
  EXPECT(done == 1, "reset stops the device's tasks");
  EXPECT(DAQmxResetDevice("Dev9") == DAQmxErrorInvalidDeviceID, "reset of an unknown device");
  OK(DAQmxClearTask(ao));
}

/* The unscaled reads: the converter's codes (1.2345 V on ±10 V is code 4045, 0.2345 V 768). */
static void test_unscaled_reads(void) {
  TaskHandle t = 0;
  OK(DAQmxCreateTask("raw", &t));
  OK(DAQmxCreateAIVoltageChan(t, "Dev1/ai0, Dev1/ai8", "", DAQmx_Val_RSE, -10, 10, DAQmx_Val_Volts,
                              NULL));
  OK(DAQmxCfgSampClkTiming(t, NULL, 1000.0, DAQmx_Val_Rising, DAQmx_Val_FiniteSamps, 30));
  int16 codes[60];
  int32 read = 0;
  OK(DAQmxReadBinaryI16(t, 10, 2.0, DAQmx_Val_GroupByChannel, codes, 60, &read, NULL));
  int right = read == 10;
  for (int i = 0; i < 10; ++i) right &= codes[i] == 4045 && codes[10 + i] == 768;
  EXPECT(right, "ReadBinaryI16: %d scans, %d %d", (int)read, codes[0], codes[10]);
  int32 wide[20];
  OK(DAQmxReadBinaryI32(t, 10, 2.0, DAQmx_Val_GroupByScanNumber, wide, 20, &read, NULL));
  EXPECT(read == 10 && wide[0] == 4045 && wide[1] == 768, "ReadBinaryI32 %d %d", (int)wide[0],
         (int)wide[1]);
  unsigned char bytes[40];
  int32 per = 0;
  EXPECT(DAQmxReadRaw(t, 10, 2.0, bytes, 39, &read, &per, NULL) == DAQmxErrorReadBufferTooSmall,
         "ReadRaw into 39 bytes: %s", extended());
  OK(DAQmxReadRaw(t, 10, 2.0, bytes, sizeof bytes, &read, &per, NULL));
  int16 first = 0, second = 0;
  memcpy(&first, bytes, 2);
  memcpy(&second, bytes + 2, 2);
  EXPECT(read == 10 && per == 2 && first == 4045 && second == 768, "ReadRaw %d %d %d %d", (int)read,
         (int)per, first, second);
  OK(DAQmxClearTask(t));
  OK(DAQmxCreateTask("rawao", &t));
  OK(DAQmxCreateAOVoltageChan(t, "Dev1/ao1", "", -10, 10, DAQmx_Val_Volts, NULL));
  EXPECT(DAQmxReadBinaryI16(t, 1, 1.0, 0, codes, 60, &read, NULL) == DAQmxErrorInvalidPhysChanType,
         "ReadBinaryI16 of an AO task: %s", extended());
  EXPECT(DAQmxReadRaw(t, 1, 1.0, bytes, sizeof bytes, &read, &per, NULL) ==
             DAQmxErrorInvalidPhysChanType,
         "ReadRaw of an AO task");
  OK(DAQmxClearTask(t));
}

/* Software events: every N samples acquired, and done, on the run's clock. */
static volatile int g_calls = 0, g_done = 0, g_done_status = 1, g_read_total = 0, g_good = 1;
static double g_call_t[16], g_done_t = 0, g_t0 = 0;

static int32 __CFUNC on_every_n(TaskHandle t, int32 type, uInt32 n, void* data) {
  double buf[64];
  int32 read = 0;
  const int32 st =
      DAQmxReadAnalogF64(t, (int32)n, 1.0, DAQmx_Val_GroupByChannel, buf, 64, &read, NULL);
  g_good &= st == 0 && type == DAQmx_Val_Acquired_Into_Buffer && data == &g_calls;
  for (int i = 0; i < read; ++i) g_good &= fabs(buf[i] - 1.2345) < 20.0 / 65536.0;
  g_read_total += read;
  if (g_calls < 16) g_call_t[g_calls] = mono() - g_t0;
  ++g_calls;
  return 0;
}

static int32 __CFUNC on_count(TaskHandle t, int32 type, uInt32 n, void* data) {
  (void)t;
  (void)type;
  (void)n;
  (void)data;
  ++g_calls;
  return 0;
}

static int32 __CFUNC on_done(TaskHandle t, int32 status, void* data) {
  (void)t;
  g_good &= data == &g_done;
  g_done_status = status;
  g_done_t = mono() - g_t0;
  g_done = 1;
  return 0;
}

static void test_events(void) {
  TaskHandle t = 0;
  OK(DAQmxCreateTask("events", &t));
  OK(DAQmxCreateAIVoltageChan(t, "Dev1/ai0", "", DAQmx_Val_RSE, -10, 10, DAQmx_Val_Volts, NULL));
  OK(DAQmxCfgSampClkTiming(t, NULL, 1000.0, DAQmx_Val_Rising, DAQmx_Val_FiniteSamps, 50));
  OK(DAQmxRegisterEveryNSamplesEvent(t, DAQmx_Val_Acquired_Into_Buffer, 10, 0, on_every_n,
                                     (void*)&g_calls));
  OK(DAQmxRegisterDoneEvent(t, 0, on_done, (void*)&g_done));
  EXPECT(DAQmxRegisterEveryNSamplesEvent(t, DAQmx_Val_Transferred_From_Buffer, 10, 0, on_every_n,
                                         NULL) ==
             DAQmxErrorEveryNSampsTransferredFromBufferEventNotSupportedByDevice,
         "transferred-from-buffer: %s", extended());
  g_t0 = mono();
  OK(DAQmxStartTask(t));
  EXPECT(DAQmxRegisterDoneEvent(t, 0, NULL, NULL) ==
             DAQmxErrorCannotRegisterDAQmxSoftwareEventWhileTaskIsRunning,
         "registering while running: %s", extended());
  for (int i = 0; i < 2000 && !g_done; ++i) sleep_s(0.001);
  EXPECT(g_calls == 5 && g_read_total == 50 && g_good, "every 10 of 50: %d calls, %d samples",
         g_calls, g_read_total);
  /* The k-th callback comes when the 10k-th sample is acquired (a period in, at 1 kHz). */
  for (int k = 0; k < 5 && k < g_calls; ++k)
    EXPECT(g_call_t[k] >= 0.010 * (k + 1) - 1e-6 && g_call_t[k] < 0.010 * (k + 1) + 0.005,
           "callback %d at %.4f s", k, g_call_t[k]);
  EXPECT(g_done && g_done_status == 0 && g_done_t >= 0.050 - 1e-6, "done %d status %d at %.4f s",
         g_done, g_done_status, g_done_t);
  OK(DAQmxClearTask(t));
  /* Continuous: callbacks until the program stops the task; no done event for that stop. */
  g_calls = g_done = 0;
  OK(DAQmxCreateTask("events2", &t));
  OK(DAQmxCreateAIVoltageChan(t, "Dev1/ai0", "", DAQmx_Val_RSE, -10, 10, DAQmx_Val_Volts, NULL));
  OK(DAQmxCfgSampClkTiming(t, NULL, 1000.0, DAQmx_Val_Rising, DAQmx_Val_ContSamps, 1000));
  OK(DAQmxRegisterEveryNSamplesEvent(t, DAQmx_Val_Acquired_Into_Buffer, 20, 0, on_every_n,
                                     (void*)&g_calls));
  OK(DAQmxRegisterDoneEvent(t, 0, on_done, (void*)&g_done));
  OK(DAQmxStartTask(t));
  for (int i = 0; i < 2000 && g_calls < 3; ++i) sleep_s(0.001);
  OK(DAQmxStopTask(t));
  const int calls = g_calls;
  sleep_s(0.1);
  EXPECT(calls >= 3 && g_calls == calls && !g_done, "after the stop: %d then %d calls, done %d",
         calls, g_calls, g_done);
  /* Callbacks that never read: the board's buffer overflows as it would (the events do not
   * drain it), the done event says -200279, and so does the program's next read. */
  OK(DAQmxClearTask(t));
  g_calls = g_done = 0;
  g_done_status = 0;
  OK(DAQmxCreateTask("events4", &t));
  OK(DAQmxCreateAIVoltageChan(t, "Dev1/ai0", "", DAQmx_Val_RSE, -10, 10, DAQmx_Val_Volts, NULL));
  OK(DAQmxCfgSampClkTiming(t, NULL, 10000.0, DAQmx_Val_Rising, DAQmx_Val_ContSamps, 1000));
  OK(DAQmxRegisterEveryNSamplesEvent(t, DAQmx_Val_Acquired_Into_Buffer, 100, 0, on_count,
                                     (void*)&g_calls));
  OK(DAQmxRegisterDoneEvent(t, 0, on_done, (void*)&g_done));
  OK(DAQmxStartTask(t));
  for (int i = 0; i < 3000 && !g_done; ++i) sleep_s(0.001);
  double late[10];
  int32 got = 0;
  EXPECT(g_done && g_done_status == DAQmxErrorSamplesNoLongerAvailable && g_calls >= 10,
         "unread overflow: done %d status %d after %d callbacks", g_done, g_done_status, g_calls);
  EXPECT(DAQmxReadAnalogF64(t, 10, 1.0, DAQmx_Val_GroupByChannel, late, 10, &got, NULL) ==
             DAQmxErrorSamplesNoLongerAvailable,
         "the read after it: %s", extended());
  OK(DAQmxStopTask(t));
  /* An interval the buffer is not a multiple of; an unbuffered task. */
  OK(DAQmxRegisterEveryNSamplesEvent(t, DAQmx_Val_Acquired_Into_Buffer, 300, 0, on_every_n, NULL));
  EXPECT(DAQmxStartTask(t) == DAQmxErrorBufferSizeNotMultipleOfEveryNSampsEventIntervalWhenDMA,
         "1000 / 300: %s", extended());
  OK(DAQmxClearTask(t));
  OK(DAQmxCreateTask("events3", &t));
  OK(DAQmxCreateAIVoltageChan(t, "Dev1/ai0", "", DAQmx_Val_RSE, -10, 10, DAQmx_Val_Volts, NULL));
  OK(DAQmxRegisterEveryNSamplesEvent(t, DAQmx_Val_Acquired_Into_Buffer, 10, 0, on_every_n, NULL));
  EXPECT(DAQmxStartTask(t) == DAQmxErrorEveryNSamplesAcqIntoBufferEventNotSupportedByDevice,
         "on-demand task: %s", extended());
  OK(DAQmxClearTask(t));
}

int main(void) {
  test_system_and_devices();
  test_error_strings();
  test_task_life_cycle();
  test_channel_errors();
  test_analog();
  test_finite_and_continuous();
  test_hw_timed_single_point();
  test_counters();
  test_digital_and_reset();
  test_unscaled_reads();
  test_events();
  printf("%d checks, %d failed\n", g_checks, g_failed);
  return g_failed == 0 ? 0 : 1;
}
