/* SPDX-License-Identifier: MIT
 * The double pendulum's LQR with integral action (docs/references/rigs.md §2) written for the
 * Linux comedi stack instead of NI-DAQmx: the same two PCI-6221 boards through the kernel's
 * ni_pcimio driver and comedilib, as a PREEMPT_RT or Xenomai lab runs them.
 *   /dev/comedi0 (Dev1) GPCT0  cart: motor encoder 500 p/rev, X4, 40 mm per motor turn
 *   /dev/comedi0 (Dev1) GPCT1  joint 1 (θ1 from upright): 2000 p/rev, X4
 *   /dev/comedi1 (Dev2) GPCT0  elbow (rod 2 relative to rod 1): 2000 p/rev, X4; θ2 = θ1 + elbow
 *   /dev/comedi0 (Dev1) AO 0   Sabertooth 2x20 analog input, 0-5 V, 2.5 V = stop
 * The counters are set up for quadrature decoding as comedilib's gpct_encoder demo does, on the
 * board's default PFI lines. The loop is paced by clock_nanosleep(TIMER_ABSTIME) on
 * CLOCK_MONOTONIC (--clock sleep, the default) or by a streamed AI acquisition of ai0 whose
 * scans are read() one per period (--clock ai). u = −K x + K1 ξ, ξ̇ = −x0, gain set #1, K1 = 0.5.
 * Safe stop (2.5 V) on exit, SIGINT/SIGTERM, a streak of late periods, or |x| > 0.23 m.
 */
#include <comedilib.h>
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static volatile sig_atomic_t g_stop = 0;
static void on_signal(int sig) {
  (void)sig;
  g_stop = 1;
}

static comedi_t* g_dev1;
static comedi_t* g_dev2;
static int g_ao = -1;
static lsampl_t g_stop_code;

static void safe_stop(void) {
  if (g_dev1 != NULL && g_ao >= 0)
    comedi_data_write(g_dev1, (unsigned)g_ao, 0, 0, AREF_GROUND, g_stop_code);
  if (g_dev1 != NULL) comedi_close(g_dev1);
  if (g_dev2 != NULL) comedi_close(g_dev2);
  g_dev1 = g_dev2 = NULL;
}

static int fail(const char* what) {
  fprintf(stderr, "double_pendulum_lqr_comedi: %s: %s\n", what, comedi_strerror(comedi_errno()));
  safe_stop();
  return 1;
}

/* NI_GPCT_PFI_OTHER_SELECT(pfi) of <comedi.h>. */
static unsigned pfi_other(unsigned pfi) { return NI_GPCT_PFI_OTHER_SELECT(pfi); }

/* Quadrature X4 decoding on counter subdevice `subd` with A, B, Z on the given PFI lines. */
static int setup_encoder(comedi_t* dev, unsigned subd, unsigned a, unsigned b, unsigned z) {
  if (comedi_reset(dev, subd) < 0) return -1;
  for (unsigned chan = 0; chan < 3; ++chan)
    if (comedi_data_write(dev, subd, chan, 0, 0, 0) < 0) return -1;
  if (comedi_set_gate_source(dev, subd, 0, 0, NI_GPCT_DISABLED_GATE_SELECT) < 0) return -1;
  if (comedi_set_gate_source(dev, subd, 0, 1, NI_GPCT_DISABLED_GATE_SELECT) < 0) return -1;
  if (comedi_set_other_source(dev, subd, 0, NI_GPCT_SOURCE_ENCODER_A, pfi_other(a)) < 0) return -1;
  if (comedi_set_other_source(dev, subd, 0, NI_GPCT_SOURCE_ENCODER_B, pfi_other(b)) < 0) return -1;
  if (comedi_set_other_source(dev, subd, 0, NI_GPCT_SOURCE_ENCODER_Z, pfi_other(z)) < 0) return -1;
  const unsigned mode =
      NI_GPCT_COUNTING_MODE_QUADRATURE_X4_BITS | NI_GPCT_COUNTING_DIRECTION_HW_UP_DOWN_BITS;
  if (comedi_set_counter_mode(dev, subd, 0, mode) < 0) return -1;
  return comedi_arm(dev, subd, NI_GPCT_ARM_IMMEDIATE);
}

/* The counter's count as a signed number of quadrature edges. */
static int read_count(comedi_t* dev, unsigned subd, double* counts) {
  lsampl_t raw = 0;
  if (comedi_data_read(dev, subd, 0, 0, 0, &raw) < 0) return -1;
  *counts = (double)(int32_t)raw;
  return 0;
}

static void usage(void) {
  fprintf(stderr,
          "usage: double_pendulum_lqr_comedi [--duration S] [--rate HZ] [--ki K1]\n"
          "                                  [--gains k1,k2,k3,k4,k5,k6] [--clock sleep|ai]\n"
          "                                  [--late-limit N] [--verbose]\n");
}

static long long ns_of(const struct timespec* t) { return t->tv_sec * 1000000000LL + t->tv_nsec; }

int main(int argc, char** argv) {
  double duration = 20.0, rate = 200.0, ki = 0.5, limit_x = 0.23;
  double K[6] = {1.0, 0.79, -45.92, 1.35, 94.14, 15.87}; /* gain set #1: Q = I, R = 1 */
  int late_limit = 10, verbose = 0, ai_clock = 0;
  for (int i = 1; i < argc; ++i) {
    if (!strcmp(argv[i], "--duration") && i + 1 < argc)
      duration = atof(argv[++i]);
    else if (!strcmp(argv[i], "--rate") && i + 1 < argc)
      rate = atof(argv[++i]);
    else if (!strcmp(argv[i], "--ki") && i + 1 < argc)
      ki = atof(argv[++i]);
    else if (!strcmp(argv[i], "--late-limit") && i + 1 < argc)
      late_limit = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--clock") && i + 1 < argc) {
      const char* c = argv[++i];
      if (!strcmp(c, "ai"))
        ai_clock = 1;
      else if (strcmp(c, "sleep") != 0) {
        usage();
        return 2;
      }
    } else if (!strcmp(argv[i], "--gains") && i + 1 < argc) {
      if (sscanf(argv[++i], "%lf,%lf,%lf,%lf,%lf,%lf", &K[0], &K[1], &K[2], &K[3], &K[4], &K[5]) !=
          6) {
        usage();
        return 2;
      }
    } else if (!strcmp(argv[i], "--verbose"))
      verbose = 1;
    else {
      usage();
      return 2;
    }
  }
  if (!(rate > 0) || !(duration > 0)) {
    usage();
    return 2;
  }
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, NULL);
  sigaction(SIGTERM, &sa, NULL);

  g_dev1 = comedi_open("/dev/comedi0");
  if (g_dev1 == NULL) return fail("/dev/comedi0");
  g_dev2 = comedi_open("/dev/comedi1");
  if (g_dev2 == NULL) return fail("/dev/comedi1");
  const int ctr1 = comedi_find_subdevice_by_type(g_dev1, COMEDI_SUBD_COUNTER, 0);
  const int ctr1b =
      ctr1 < 0 ? -1
               : comedi_find_subdevice_by_type(g_dev1, COMEDI_SUBD_COUNTER, (unsigned)ctr1 + 1);
  const int ctr2 = comedi_find_subdevice_by_type(g_dev2, COMEDI_SUBD_COUNTER, 0);
  g_ao = comedi_find_subdevice_by_type(g_dev1, COMEDI_SUBD_AO, 0);
  if (ctr1 < 0 || ctr1b < 0 || ctr2 < 0 || g_ao < 0) return fail("finding the counters and the AO");
  /* The drive: 2.5 V (stop) first, on the AO's ±10 V range. */
  comedi_range* ao_range = comedi_get_range(g_dev1, (unsigned)g_ao, 0, 0);
  const lsampl_t ao_max = comedi_get_maxdata(g_dev1, (unsigned)g_ao, 0);
  if (ao_range == NULL || ao_max == 0) return fail("the AO range");
  g_stop_code = comedi_from_phys(2.5, ao_range, ao_max);
  if (comedi_data_write(g_dev1, (unsigned)g_ao, 0, 0, AREF_GROUND, g_stop_code) < 0)
    return fail("AO write");
  /* The default PFI lines of ctr0 (A PFI8, B PFI10, Z PFI9) and ctr1 (PFI3, PFI11, PFI4). */
  if (setup_encoder(g_dev1, (unsigned)ctr1, 8, 10, 9) < 0) return fail("Dev1 GPCT0 (cart)");
  if (setup_encoder(g_dev1, (unsigned)ctr1b, 3, 11, 4) < 0) return fail("Dev1 GPCT1 (joint 1)");
  if (setup_encoder(g_dev2, (unsigned)ctr2, 8, 10, 9) < 0) return fail("Dev2 GPCT0 (elbow)");

  const double T = 1.0 / rate;
  const long long period_ns = (long long)(T * 1e9 + 0.5);
  int ai_fd = -1;
  if (ai_clock) {
    /* A continuous acquisition of ai0 whose scans come one per period: read() blocks until each. */
    const int ai = comedi_find_subdevice_by_type(g_dev1, COMEDI_SUBD_AI, 0);
    if (ai < 0) return fail("finding the AI");
    static unsigned chanlist[1];
    chanlist[0] = CR_PACK(0, 0, AREF_GROUND);
    comedi_cmd cmd;
    if (comedi_get_cmd_generic_timed(g_dev1, (unsigned)ai, &cmd, 1, (unsigned)period_ns) < 0)
      return fail("comedi_get_cmd_generic_timed");
    cmd.chanlist = chanlist;
    cmd.chanlist_len = 1;
    cmd.scan_end_arg = 1;
    cmd.stop_src = TRIG_NONE;
    cmd.stop_arg = 0;
    if (comedi_command_test(g_dev1, &cmd) < 0 || comedi_command_test(g_dev1, &cmd) != 0)
      return fail("the AI command's test");
    if (cmd.scan_begin_arg != (unsigned)period_ns) {
      fprintf(stderr, "double_pendulum_lqr_comedi: the AI clock runs at %u ns, not %lld ns\n",
              cmd.scan_begin_arg, period_ns);
      safe_stop();
      return 1;
    }
    if (comedi_command(g_dev1, &cmd) < 0) return fail("comedi_command");
    ai_fd = comedi_fileno(g_dev1);
  }

  double prev[3] = {0, 0, 0}, xi = 0.0;
  int have_prev = 0, late_streak = 0, late_total = 0, reason = 0;
  const long steps = (long)(duration * rate + 0.5);
  struct timespec next;
  clock_gettime(CLOCK_MONOTONIC, &next);
  long k = 0;
  for (; k < steps && !g_stop; ++k) {
    int late = 0;
    if (ai_clock) {
      sampl_t scan;
      const ssize_t n = read(ai_fd, &scan, sizeof scan);
      if (n < 0 && errno == EINTR) continue;
      if (n != (ssize_t)sizeof scan) {
        fprintf(stderr, "double_pendulum_lqr_comedi: read of the AI clock: %s\n",
                n < 0 ? strerror(errno) : "end of the acquisition");
        safe_stop();
        return 1;
      }
      /* More than one scan waiting: the loop fell a period behind. */
      late = comedi_get_buffer_contents(g_dev1, 0) >= (int)sizeof scan;
    } else {
      long long t = ns_of(&next) + period_ns;
      next.tv_sec = t / 1000000000LL;
      next.tv_nsec = t % 1000000000LL;
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR && !g_stop) {
      }
      struct timespec now;
      clock_gettime(CLOCK_MONOTONIC, &now);
      late = ns_of(&now) - ns_of(&next) > period_ns / 2;
    }
    if (late) {
      ++late_total;
      if (++late_streak > late_limit) {
        reason = 1;
        break;
      }
    } else {
      late_streak = 0;
    }
    double c_cart = 0, c_th1 = 0, c_elbow = 0;
    if (read_count(g_dev1, (unsigned)ctr1, &c_cart) < 0 ||
        read_count(g_dev1, (unsigned)ctr1b, &c_th1) < 0 ||
        read_count(g_dev2, (unsigned)ctr2, &c_elbow) < 0)
      return fail("reading the encoders");
    const double x0 = c_cart * 0.04 / (4.0 * 500.0);
    const double th1 = c_th1 * 2.0 * M_PI / (4.0 * 2000.0);
    const double th2 = th1 + c_elbow * 2.0 * M_PI / (4.0 * 2000.0);
    if (fabs(x0) > limit_x) {
      reason = 2;
      break;
    }
    const double q[3] = {x0, th1, th2};
    double rates[3] = {0, 0, 0};
    if (have_prev)
      for (int i = 0; i < 3; ++i) rates[i] = (q[i] - prev[i]) / T;
    memcpy(prev, q, sizeof prev);
    have_prev = 1;
    const double x[6] = {x0, rates[0], th1, rates[1], th2, rates[2]};
    xi += T * (0.0 - x0);
    double u = ki * xi;
    for (int i = 0; i < 6; ++i) u -= K[i] * x[i];
    if (u > 2.5) u = 2.5;
    if (u < -2.5) u = -2.5;
    if (comedi_data_write(g_dev1, (unsigned)g_ao, 0, 0, AREF_GROUND,
                          comedi_from_phys(2.5 + u, ao_range, ao_max)) < 0)
      return fail("AO write");
    if (verbose && k % (long)rate == 0)
      printf("t=%6.2f x=%+.4f th1=%+.4f th2=%+.4f u=%+.3f\n", k * T, x0, th1, th2, u);
  }
  if (ai_clock) comedi_cancel(g_dev1, 0);
  safe_stop();
  if (reason == 1) {
    fprintf(stderr,
            "double_pendulum_lqr_comedi: %d late periods in a row (%d in all): stopped, drive at "
            "2.5 V\n",
            late_streak, late_total);
    return 3;
  }
  if (reason == 2) {
    fprintf(stderr, "double_pendulum_lqr_comedi: cart beyond %.2f m: stopped, drive at 2.5 V\n",
            limit_x);
    return 4;
  }
  printf("double_pendulum_lqr_comedi: %ld periods at %.0f Hz, %d late%s\n", k, rate, late_total,
         g_stop ? " (interrupted)" : "");
  return 0;
}
