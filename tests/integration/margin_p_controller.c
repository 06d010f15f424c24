/* SPDX-License-Identifier: MIT
 * A proportional controller through NI-DAQmx, libc only: the delay-margin test's controller
 * (tests/integration/test_margin.py). Hardware-timed single point at RATE Hz on Dev1/ai0: wait
 * for the sample clock, read y, write u = -K y to Dev1/ao0 (±10 V), until SIGINT/SIGTERM.
 *   margin_p_controller K RATE_HZ */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>

#include "NIDAQmx.h"

static volatile sig_atomic_t g_stop = 0;
static void on_signal(int sig) {
  (void)sig;
  g_stop = 1;
}

#define CHECK(call)                                                   \
  do {                                                                \
    if (DAQmxFailed(call)) {                                          \
      char info_[2048];                                               \
      DAQmxGetExtendedErrorInfo(info_, sizeof info_);                 \
      fprintf(stderr, "margin_p_controller: %s: %s\n", #call, info_); \
      return 1;                                                       \
    }                                                                 \
  } while (0)

int main(int argc, char** argv) {
  if (argc != 3) {
    fprintf(stderr, "usage: margin_p_controller K RATE_HZ\n");
    return 2;
  }
  const double k = atof(argv[1]), rate = atof(argv[2]);
  struct sigaction sa = {0};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, NULL);
  sigaction(SIGTERM, &sa, NULL);
  TaskHandle ai = 0, ao = 0;
  CHECK(DAQmxCreateTask("y", &ai));
  CHECK(DAQmxCreateAIVoltageChan(ai, "Dev1/ai0", "", DAQmx_Val_RSE, -10.0, 10.0, DAQmx_Val_Volts,
                                 NULL));
  CHECK(DAQmxCfgSampClkTiming(ai, "", rate, DAQmx_Val_Rising, DAQmx_Val_HWTimedSinglePoint, 1));
  CHECK(DAQmxCreateTask("u", &ao));
  CHECK(DAQmxCreateAOVoltageChan(ao, "Dev1/ao0", "", -10.0, 10.0, DAQmx_Val_Volts, NULL));
  CHECK(DAQmxStartTask(ai));
  while (!g_stop) {
    bool32 late = 0;
    if (DAQmxFailed(DAQmxWaitForNextSampleClock(ai, 1.0, &late))) break;
    float64 y = 0.0;
    CHECK(DAQmxReadAnalogScalarF64(ai, 1.0, &y, NULL));
    double u = -k * y;
    if (u > 10.0) u = 10.0;
    if (u < -10.0) u = -10.0;
    CHECK(DAQmxWriteAnalogScalarF64(ao, 1, 1.0, u, NULL));
  }
  DAQmxWriteAnalogScalarF64(ao, 1, 1.0, 0.0, NULL);
  DAQmxClearTask(ai);
  DAQmxClearTask(ao);
  return 0;
}
