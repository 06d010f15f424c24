/* SPDX-License-Identifier: MIT
 * comedi conformance of the preload's /dev/comedi0 against `hil serve scenarios/daq_bench.toml`
 * (docs/comedi.md; the facts: docs/references/devices.md §3.7 and the kernel's comedi core and
 * ni_pcimio driver): what ni_pcimio says about a PCI-6221, single readings with the board's
 * quantisation, the AO loopback, DIO lines, a quadrature counter on the bench's encoder, the
 * kernel's errno for bad requests, streamed acquisitions (finite, continuous, internally
 * triggered, overflowing), mmap of the buffer, locks. comedilib and libc only. Prints one line per
 * failed check and exits non-zero if any failed.
 * The bench: ai0 = 1.2345 V, ai8 = 0.2345 V, ai1 = ao0 (a loopback), ctr0's encoder (2000 p/rev)
 * on a shaft turning at ao0 rad/s. */
#include <comedilib.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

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

/* A call that must fail with errno `e`. */
#define EXPECT_ERRNO(call, e)                                                                  \
  do {                                                                                         \
    errno = 0;                                                                                 \
    const int r_ = (call);                                                                     \
    const int err_ = errno;                                                                    \
    EXPECT(r_ < 0 && err_ == (e), "%s returned %d, errno %d (%s), wanted %s", #call, r_, err_, \
           strerror(err_), #e);                                                                \
  } while (0)

static double mono(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void sleep_s(double s) {
  struct timespec ts = {(time_t)s, (long)((s - (time_t)s) * 1e9)};
  nanosleep(&ts, NULL);
}

/* The unsigned comedi sample of `volts` on a ±`range_v` 16-bit converter (straight binary). */
static lsampl_t sample_of(double volts, double range_v) {
  double code = round(volts / (2.0 * range_v / 65536.0));
  if (code > 32767) code = 32767;
  if (code < -32768) code = -32768;
  return (lsampl_t)(code + 32768);
}

static comedi_t* dev;

static void test_board(void) {
  EXPECT(comedi_get_version_code(dev) == 0x00074c, "version 0x%x",
         (unsigned)comedi_get_version_code(dev));
  EXPECT(strcmp(comedi_get_driver_name(dev), "ni_pcimio") == 0, "driver %s",
         comedi_get_driver_name(dev));
  EXPECT(strcmp(comedi_get_board_name(dev), "pci-6221") == 0, "board %s",
         comedi_get_board_name(dev));
  EXPECT(comedi_get_n_subdevices(dev) == 14, "%d subdevices", comedi_get_n_subdevices(dev));
  EXPECT(comedi_get_read_subdevice(dev) == 0, "read subdevice %d", comedi_get_read_subdevice(dev));
  EXPECT(comedi_get_write_subdevice(dev) == 1, "write subdevice %d",
         comedi_get_write_subdevice(dev));
  /* ni_E_init's 14 subdevices for a PCI-6221: type, channels, maxdata, flags (SUBDINFO). */
  static const struct {
    int type, n_chan;
    unsigned long maxdata;
    unsigned flags;
  } want[14] = {
      {COMEDI_SUBD_AI, 16, 0xFFFF, 0x01f1b000},
      {COMEDI_SUBD_AO, 2, 0xFFFF, 0x02127000},
      {COMEDI_SUBD_DIO, 8, 1, 0x10035000},
      {COMEDI_SUBD_UNUSED, 0, 0, 0},
      {COMEDI_SUBD_UNUSED, 0, 0, 0},
      {COMEDI_SUBD_CALIB, 1, 0, 0x00040000},
      {COMEDI_SUBD_MEMORY, 1024, 0xFF, 0x00050000},
      {COMEDI_SUBD_DIO, 16, 1, 0x00070000},
      {COMEDI_SUBD_UNUSED, 0, 0, 0},
      {COMEDI_SUBD_SERIAL, 1, 0xFF, 0x00070000},
      {COMEDI_SUBD_DIO, 8, 1, 0x00070000},
      {COMEDI_SUBD_COUNTER, 3, 0xFFFFFFFF, 0x10039000},
      {COMEDI_SUBD_COUNTER, 3, 0xFFFFFFFF, 0x10039000},
      {COMEDI_SUBD_COUNTER, 1, 0xF, 0x00030000},
  };
  for (unsigned s = 0; s < 14; ++s) {
    EXPECT(comedi_get_subdevice_type(dev, s) == want[s].type, "subdevice %u type %d", s,
           comedi_get_subdevice_type(dev, s));
    if (want[s].type == COMEDI_SUBD_UNUSED) continue;
    EXPECT(comedi_get_n_channels(dev, s) == want[s].n_chan, "subdevice %u: %d channels", s,
           comedi_get_n_channels(dev, s));
    EXPECT(comedi_get_maxdata(dev, s, 0) == want[s].maxdata, "subdevice %u maxdata %lu", s,
           (unsigned long)comedi_get_maxdata(dev, s, 0));
    EXPECT((unsigned)comedi_get_subdevice_flags(dev, s) == want[s].flags,
           "subdevice %u flags 0x%08x", s, (unsigned)comedi_get_subdevice_flags(dev, s));
  }
  /* range_ni_M_ai_622x, range_bipolar10, range_digital (0-5 V), range_unknown. */
  static const double ai[4] = {10, 5, 1, 0.2};
  EXPECT(comedi_get_n_ranges(dev, 0, 0) == 4, "%d AI ranges", comedi_get_n_ranges(dev, 0, 0));
  for (unsigned r = 0; r < 4; ++r) {
    const comedi_range* rg = comedi_get_range(dev, 0, 0, r);
    EXPECT(
        rg && fabs(rg->min + ai[r]) < 1e-9 && fabs(rg->max - ai[r]) < 1e-9 && rg->unit == UNIT_volt,
        "AI range %u [%g, %g]", r, rg ? rg->min : 0, rg ? rg->max : 0);
  }
  const comedi_range* ao = comedi_get_range(dev, 1, 0, 0);
  EXPECT(comedi_get_n_ranges(dev, 1, 0) == 1 && ao && ao->min == -10 && ao->max == 10, "AO range");
  const comedi_range* dio = comedi_get_range(dev, 2, 0, 0);
  EXPECT(dio && dio->min == 0 && dio->max == 5 && dio->unit == UNIT_volt, "DIO range");
  const comedi_range* ctr = comedi_get_range(dev, 11, 0, 0);
  EXPECT(ctr && ctr->min == 0 && ctr->max == 1 && ctr->unit == UNIT_none, "counter range");
  EXPECT(comedi_find_subdevice_by_type(dev, COMEDI_SUBD_COUNTER, 0) == 11, "first counter");
}

static void test_single_readings(void) {
  lsampl_t v = 0;
  EXPECT(comedi_data_read(dev, 0, 0, 0, AREF_GROUND, &v) == 1 && v == sample_of(1.2345, 10),
         "ai0 ±10 V: %u, want %u", (unsigned)v, (unsigned)sample_of(1.2345, 10));
  EXPECT(comedi_data_read(dev, 0, 0, 1, AREF_GROUND, &v) == 1 && v == sample_of(1.2345, 5),
         "ai0 ±5 V: %u, want %u", (unsigned)v, (unsigned)sample_of(1.2345, 5));
  EXPECT(comedi_data_read(dev, 0, 0, 2, AREF_GROUND, &v) == 1 && v == 65535,
         "ai0 ±1 V saturates: %u", (unsigned)v);
  EXPECT(comedi_data_read(dev, 0, 8, 0, AREF_GROUND, &v) == 1 && v == sample_of(0.2345, 10),
         "ai8: %u", (unsigned)v);
  EXPECT(comedi_data_read(dev, 0, 0, 0, AREF_DIFF, &v) == 1 && v == sample_of(1.0, 10),
         "ai0 DIFF (ai0 - ai8 = 1 V): %u, want %u", (unsigned)v, (unsigned)sample_of(1.0, 10));
  const double phys = comedi_to_phys(v, comedi_get_range(dev, 0, 0, 0), 65535);
  EXPECT(fabs(phys - 1.0) < 20.0 / 65535, "comedi_to_phys %g", phys);
  /* n readings in one instruction. */
  lsampl_t many[300];
  comedi_insn insn = {INSN_READ, 300, many, 0, CR_PACK(0, 0, AREF_GROUND), {0, 0, 0}};
  EXPECT(comedi_do_insn(dev, &insn) == 300, "300 readings");
  int same = 1;
  for (int i = 0; i < 300; ++i) same &= many[i] == sample_of(1.2345, 10);
  EXPECT(same, "300 readings of ai0");
  /* INSN_GTOD: the run's clock. */
  lsampl_t tod[2] = {0, 0};
  comedi_insn gtod = {INSN_GTOD, 2, tod, 0, 0, {0, 0, 0}};
  struct timeval tv;
  gettimeofday(&tv, NULL);
  EXPECT(comedi_do_insn(dev, &gtod) == 2 && labs((long)tod[0] - (long)tv.tv_sec) <= 1,
         "INSN_GTOD %u s, gettimeofday %ld s", (unsigned)tod[0], (long)tv.tv_sec);
}

static void test_ao_and_dio(void) {
  /* ao0 → ai1 (the loopback): 2.0 V on ±10 V is code 6553 (1.99982 V); ai1 sees the same code. */
  comedi_range* r = comedi_get_range(dev, 1, 0, 0);
  const lsampl_t code = comedi_from_phys(2.0, r, 65535);
  EXPECT(code == 39321, "comedi_from_phys(2 V) = %u", (unsigned)code);
  EXPECT(comedi_data_write(dev, 1, 0, 0, AREF_GROUND, code) == 1, "AO write");
  lsampl_t back = 0, loop = 0;
  EXPECT(comedi_data_read(dev, 1, 0, 0, AREF_GROUND, &back) == 1 && back == code, "AO readback %u",
         (unsigned)back);
  sleep_s(0.01); /* the plant's next step carries it to ai1 */
  EXPECT(comedi_data_read(dev, 0, 1, 0, AREF_GROUND, &loop) == 1 && loop == code,
         "ai1 (loopback of ao0) %u, want %u", (unsigned)loop, (unsigned)code);
  /* DIO: lines 0-3 out, 4-7 in. */
  for (unsigned line = 0; line < 8; ++line)
    EXPECT(comedi_dio_config(dev, 2, line, line < 4 ? COMEDI_OUTPUT : COMEDI_INPUT) >= 0,
           "dio_config %u", line);
  unsigned bits = 0x05;
  EXPECT(comedi_dio_bitfield2(dev, 2, 0x0F, &bits, 0) >= 0, "bitfield");
  EXPECT((bits & 0x0F) == 0x05, "lines after writing 0101: 0x%02x", bits);
  unsigned dir = 99;
  EXPECT(comedi_dio_get_config(dev, 2, 1, &dir) >= 0 && dir == COMEDI_OUTPUT, "line 1 out");
  EXPECT(comedi_dio_get_config(dev, 2, 6, &dir) >= 0 && dir == COMEDI_INPUT, "line 6 in");
  unsigned bit = 9;
  EXPECT(comedi_dio_write(dev, 2, 1, 1) == 1 && comedi_dio_read(dev, 2, 1, &bit) == 1 && bit == 1,
         "line 1 written high reads %u", bit);
  /* INSN_BITS from a base channel: mask and bits count from line 4 (lines 4 and 5 out). */
  EXPECT(comedi_dio_config(dev, 2, 4, COMEDI_OUTPUT) >= 0 &&
             comedi_dio_config(dev, 2, 5, COMEDI_OUTPUT) >= 0,
         "lines 4, 5 out");
  bits = 0x3;
  EXPECT(comedi_dio_bitfield2(dev, 2, 0x3, &bits, 4) >= 0 && (bits & 0x3) == 0x3,
         "bits from line 4: 0x%x", bits);
  bits = 0;
  EXPECT(comedi_dio_bitfield2(dev, 2, 0, &bits, 0) >= 0 && (bits & 0x3F) == 0x37,
         "the port after it: 0x%02x, want lines 0, 1, 2, 4, 5", bits);
}

static int setup_encoder(unsigned subd, unsigned a, unsigned b, unsigned z) {
  if (comedi_reset(dev, subd) < 0) return -1;
  for (unsigned chan = 0; chan < 3; ++chan)
    if (comedi_data_write(dev, subd, chan, 0, 0, 0) < 0) return -1;
  if (comedi_set_gate_source(dev, subd, 0, 0, NI_GPCT_DISABLED_GATE_SELECT) < 0) return -1;
  if (comedi_set_gate_source(dev, subd, 0, 1, NI_GPCT_DISABLED_GATE_SELECT) < 0) return -1;
  if (comedi_set_other_source(dev, subd, 0, NI_GPCT_SOURCE_ENCODER_A, NI_GPCT_PFI_OTHER_SELECT(a)) <
      0)
    return -1;
  if (comedi_set_other_source(dev, subd, 0, NI_GPCT_SOURCE_ENCODER_B, NI_GPCT_PFI_OTHER_SELECT(b)) <
      0)
    return -1;
  if (comedi_set_other_source(dev, subd, 0, NI_GPCT_SOURCE_ENCODER_Z, NI_GPCT_PFI_OTHER_SELECT(z)) <
      0)
    return -1;
  if (comedi_set_counter_mode(dev, subd, 0,
                              NI_GPCT_COUNTING_MODE_QUADRATURE_X4_BITS |
                                  NI_GPCT_COUNTING_DIRECTION_HW_UP_DOWN_BITS) < 0)
    return -1;
  return comedi_arm(dev, subd, NI_GPCT_ARM_IMMEDIATE);
}

static int32_t count_of(unsigned subd) {
  lsampl_t raw = 0;
  if (comedi_data_read(dev, subd, 0, 0, 0, &raw) < 0) return INT32_MIN;
  return (int32_t)raw;
}

static void test_counter(void) {
  /* ao0 = 1.99982 V: the shaft turns at that many rad/s; X4 of 2000 p/rev is 8000 counts/turn. */
  EXPECT(setup_encoder(11, 8, 10, 9) == 0, "encoder setup: %s", comedi_strerror(comedi_errno()));
  const double rate = 6553 * 20.0 / 65536 * 8000 / (2 * M_PI);
  const int32_t c0 = count_of(11);
  const double t0 = mono();
  sleep_s(0.3);
  const int32_t c1 = count_of(11);
  const double seen = (c1 - c0) / (mono() - t0);
  EXPECT(fabs(seen - rate) < 0.05 * rate, "counts/s %.0f, want %.0f", seen, rate);
  /* Loaded while armed: the count goes on from the value. */
  EXPECT(comedi_data_write(dev, 11, 0, 0, 0, 100000) == 1, "load 100000");
  const int32_t c2 = count_of(11);
  EXPECT(c2 >= 100000 && c2 < 100000 + rate, "count after the load %d", c2);
  lsampl_t status[3] = {INSN_CONFIG_GET_COUNTER_STATUS, 0, 0};
  comedi_insn st = {INSN_CONFIG, 3, status, 11, 0, {0, 0, 0}};
  EXPECT(comedi_do_insn(dev, &st) >= 0 && (status[1] & COMEDI_COUNTER_ARMED), "status 0x%x",
         (unsigned)status[1]);
  /* Reset: disarmed at 0, and it stays there. */
  EXPECT(comedi_reset(dev, 11) == 0, "reset");
  EXPECT(count_of(11) == 0, "count after reset %d", count_of(11));
  /* The encoder is on PFI8/10/9: a counter routed to PFI0/1/2 never sees it. */
  EXPECT(setup_encoder(11, 0, 1, 2) == 0, "setup on PFI0-2");
  sleep_s(0.1);
  EXPECT(count_of(11) == 0, "count on the wrong lines %d", count_of(11));
  /* Re-routed while armed: the board takes the new input at once (A on PFI0: no more counts). */
  EXPECT(setup_encoder(11, 8, 10, 9) == 0, "setup");
  EXPECT(comedi_set_other_source(dev, 11, 0, NI_GPCT_SOURCE_ENCODER_A,
                                 NI_GPCT_PFI_OTHER_SELECT(0)) == 0,
         "A to PFI0 while armed");
  const int32_t r0 = count_of(11);
  sleep_s(0.1);
  EXPECT(abs(count_of(11) - r0) <= 1, "counts after A left the encoder: %d", count_of(11) - r0);
  /* What the board model does not count is refused, not ignored: terminal-count modes, an
   * internal timebase chosen while armed. */
  EXPECT_ERRNO(
      comedi_set_counter_mode(dev, 11, 0,
                              NI_GPCT_COUNTING_MODE_QUADRATURE_X4_BITS | NI_GPCT_DISARM_AT_TC_BITS),
      EOPNOTSUPP);
  EXPECT(comedi_reset(dev, 11) == 0 && setup_encoder(11, 8, 10, 9) == 0, "setup");
  EXPECT(comedi_set_clock_source(dev, 11, 0, NI_GPCT_PFI_CLOCK_SRC_BITS(8), 0) == 0,
         "source PFI8: %s", comedi_strerror(comedi_errno()));
  EXPECT(
      comedi_set_counter_mode(
          dev, 11, 0, NI_GPCT_COUNTING_MODE_NORMAL_BITS | NI_GPCT_COUNTING_DIRECTION_UP_BITS) == 0,
      "edge counting of PFI8 while armed: %s", comedi_strerror(comedi_errno()));
  EXPECT_ERRNO(comedi_set_clock_source(dev, 11, 0, NI_GPCT_TIMEBASE_1_CLOCK_SRC_BITS, 50),
               EOPNOTSUPP);
  unsigned src = 0, period = 0;
  EXPECT(comedi_get_clock_source(dev, 11, 0, &src, &period) == 0 &&
             src == NI_GPCT_PFI_CLOCK_SRC_BITS(8),
         "the refused source left PFI8 in place: 0x%x", src);
  EXPECT(comedi_reset(dev, 11) == 0, "reset");
  /* Down-counting, gating, hardware arm: not emulated, said and refused. */
  EXPECT_ERRNO(comedi_arm(dev, 11, NI_GPCT_HW_ARM), EOPNOTSUPP);
  EXPECT(comedi_set_gate_source(dev, 11, 0, 0, NI_GPCT_PFI_GATE_SELECT(9)) == 0, "gate (disarmed)");
  EXPECT_ERRNO(comedi_arm(dev, 11, NI_GPCT_ARM_IMMEDIATE), EOPNOTSUPP);
  EXPECT(comedi_set_gate_source(dev, 11, 0, 0, NI_GPCT_DISABLED_GATE_SELECT) == 0, "no gate");
  EXPECT(setup_encoder(11, 8, 10, 9) == 0, "setup again");
  EXPECT_ERRNO(comedi_set_other_source(dev, 11, 0, NI_GPCT_SOURCE_ENCODER_A, 0x1234), EINVAL);
}

static void test_errors(void) {
  lsampl_t v = 0;
  EXPECT_ERRNO(comedi_data_read(dev, 3, 0, 0, 0, &v), EIO);            /* unused subdevice */
  EXPECT_ERRNO(comedi_data_read(dev, 0, 16, 0, 0, &v), EINVAL);        /* no ai16 */
  EXPECT_ERRNO(comedi_data_read(dev, 0, 0, 4, 0, &v), EINVAL);         /* no range 4 */
  EXPECT_ERRNO(comedi_data_read(dev, 0, 8, 0, AREF_DIFF, &v), EINVAL); /* ai8 is ai0's partner */
  EXPECT_ERRNO(comedi_data_write(dev, 1, 0, 0, 0, 65536), EINVAL);     /* above maxdata */
  EXPECT_ERRNO(comedi_data_write(dev, 0, 0, 0, 0, 1), EINVAL);         /* AI is not writable */
  EXPECT_ERRNO(comedi_data_read(dev, 6, 0, 0, 0, &v), EOPNOTSUPP);     /* EEPROM: listed only */
  EXPECT_ERRNO(comedi_data_read(dev, 5, 0, 0, 0, &v), EINVAL); /* calibration: config only */
  const int fd = comedi_fileno(dev);
  comedi_insn bad = {INSN_READ, 1, (lsampl_t*)8, 0, 0, {0, 0, 0}};
  EXPECT_ERRNO(ioctl(fd, COMEDI_INSN, &bad), EFAULT);
  EXPECT_ERRNO(ioctl(fd, COMEDI_INSN, (void*)16), EFAULT);
  EXPECT_ERRNO(ioctl(fd, COMEDI_DEVINFO, (void*)16), EFAULT);
  EXPECT_ERRNO(ioctl(fd, 0x6499), ENOTTY);
  /* The core's rules for files without a command of their own. */
  char buf[16];
  EXPECT_ERRNO((int)read(fd, buf, sizeof buf), EINVAL);
  EXPECT_ERRNO((int)write(fd, buf, sizeof buf), EINVAL);
  EXPECT_ERRNO(comedi_get_buffer_contents(dev, 0), EINVAL);
  lsampl_t trig = 0;
  comedi_insn inttrig = {INSN_INTTRIG, 1, &trig, 5, 0, {0, 0, 0}};
  EXPECT_ERRNO(ioctl(fd, COMEDI_INSN, &inttrig), EINVAL); /* no async on the calibration */
  inttrig.subdev = 0;
  EXPECT_ERRNO(ioctl(fd, COMEDI_INSN, &inttrig), EAGAIN); /* no command waits */
  comedi_devinfo info;
  EXPECT(ioctl(fd, COMEDI_SETWSUBD, 2) == 0 && ioctl(fd, COMEDI_DEVINFO, &info) == 0 &&
             info.write_subdevice == 2,
         "write subdevice 2 (the DIO streams out)");
  EXPECT(ioctl(fd, COMEDI_SETWSUBD, 1) == 0, "back to the AO");
  EXPECT_ERRNO(ioctl(fd, COMEDI_SETWSUBD, 0), EINVAL);
  /* A lone instruction of more than 65536 samples is cut to 65536 (a list's is EINVAL). */
  static lsampl_t big[70000];
  comedi_insn many = {INSN_READ, 70000, big, 0, 0, {0, 0, 0}};
  EXPECT(ioctl(fd, COMEDI_INSN, &many) == 65536, "70000 samples cut to 65536");
  comedi_insnlist biglist = {1, &many};
  EXPECT_ERRNO(ioctl(fd, COMEDI_INSNLIST, &biglist), EINVAL);
  comedi_insn wait = {INSN_WAIT, 1, &v, 0, 0, {0, 0, 0}};
  v = 200000;
  EXPECT_ERRNO(ioctl(fd, COMEDI_INSN, &wait), EINVAL); /* INSN_WAIT is under 100 µs */
  comedi_insn cfg = {INSN_CONFIG, 1, &v, 0, 0, {0, 0, 0}};
  v = 4242;
  EXPECT_ERRNO(ioctl(fd, COMEDI_INSN, &cfg), EINVAL);
  /* A list stops at its first bad instruction. */
  lsampl_t a = 0, b = 0;
  comedi_insn two[2] = {{INSN_READ, 1, &a, 0, 0, {0, 0, 0}}, {INSN_READ, 1, &b, 3, 0, {0, 0, 0}}};
  comedi_insnlist list = {2, two};
  EXPECT_ERRNO(ioctl(fd, COMEDI_INSNLIST, &list), EIO);
  EXPECT(a == sample_of(1.2345, 10), "the first of the list ran: %u", (unsigned)a);
}

static unsigned chanlist[2];

static void fill_cmd(comedi_cmd* cmd, unsigned period_ns, unsigned n, unsigned stop_src,
                     unsigned count) {
  memset(cmd, 0, sizeof *cmd);
  cmd->subdev = 0;
  cmd->start_src = TRIG_NOW;
  cmd->scan_begin_src = TRIG_TIMER;
  cmd->scan_begin_arg = period_ns;
  cmd->convert_src = TRIG_TIMER;
  cmd->convert_arg = 4000;
  cmd->scan_end_src = TRIG_COUNT;
  cmd->scan_end_arg = n;
  cmd->stop_src = stop_src;
  cmd->stop_arg = count;
  cmd->chanlist = chanlist;
  cmd->chanlist_len = n;
  chanlist[0] = CR_PACK(0, 0, AREF_GROUND);
  chanlist[1] = CR_PACK(1, 0, AREF_GROUND);
}

static long read_all(int fd, sampl_t* out, long max_bytes) {
  long total = 0;
  for (;;) {
    const ssize_t r = read(fd, (char*)out + total, (size_t)(max_bytes - total));
    if (r < 0) return errno == EPIPE ? -EPIPE : -1;
    if (r == 0) return total;
    total += r;
  }
}

static void test_commands(void) {
  comedi_cmd cmd;
  /* The driver's test: arguments adjusted to what the board can do. */
  fill_cmd(&cmd, 1, 1, TRIG_COUNT, 10);
  EXPECT(comedi_command_test(dev, &cmd) == 3 && cmd.scan_begin_arg == 4000, "scan_begin 1 ns → %u",
         cmd.scan_begin_arg);
  fill_cmd(&cmd, 1000025, 1, TRIG_COUNT, 10);
  EXPECT(comedi_command_test(dev, &cmd) == 4 && cmd.scan_begin_arg == 1000050,
         "rounded to 50 ns: %u", cmd.scan_begin_arg);
  fill_cmd(&cmd, 1000000, 1, TRIG_COUNT, 10);
  cmd.start_src = TRIG_FOLLOW;
  EXPECT(comedi_command_test(dev, &cmd) == 1, "TRIG_FOLLOW start");
  /* CMDF_BOGUS: tested, never started (EAGAIN). */
  fill_cmd(&cmd, 1000000, 1, TRIG_COUNT, 10);
  cmd.flags = CMDF_BOGUS;
  EXPECT_ERRNO(comedi_command(dev, &cmd), EAGAIN);
  EXPECT(!(comedi_get_subdevice_flags(dev, 0) & SDF_BUSY), "a bogus command is not started");
  /* A finite acquisition of 100 scans of ai0, ai1 every 1 ms: 400 bytes, then the end. */
  const int fd = comedi_fileno(dev);
  fill_cmd(&cmd, 1000000, 2, TRIG_COUNT, 100);
  EXPECT(comedi_command(dev, &cmd) == 0, "command: %s", comedi_strerror(comedi_errno()));
  EXPECT(comedi_get_subdevice_flags(dev, 0) & SDF_RUNNING, "running");
  lsampl_t v;
  EXPECT_ERRNO(comedi_data_read(dev, 0, 0, 0, 0, &v), EBUSY);
  fill_cmd(&cmd, 1000000, 1, TRIG_COUNT, 10);
  EXPECT_ERRNO(comedi_command(dev, &cmd), EBUSY);
  static sampl_t data[200000];
  const long got = read_all(fd, data, 4000);
  EXPECT(got == 400, "finite: %ld bytes", got);
  int right = got == 400;
  for (int i = 0; i < 100 && right; ++i)
    right = data[2 * i] == sample_of(1.2345, 10) && data[2 * i + 1] == 39321;
  EXPECT(right, "scans of ai0, ai1: %u %u", data[0], data[1]);
  EXPECT(!(comedi_get_subdevice_flags(dev, 0) & (SDF_RUNNING | SDF_BUSY)), "ended: 0x%x",
         (unsigned)comedi_get_subdevice_flags(dev, 0));
  /* Started by INSN_INTTRIG: nothing until the trigger. */
  fill_cmd(&cmd, 1000000, 1, TRIG_COUNT, 5);
  cmd.start_src = TRIG_INT;
  EXPECT(comedi_command(dev, &cmd) == 0, "inttrig command");
  EXPECT(comedi_get_buffer_contents(dev, 0) == 0, "no data before the trigger");
  EXPECT_ERRNO(comedi_internal_trigger(dev, 0, 1), EINVAL);
  EXPECT(comedi_internal_trigger(dev, 0, 0) == 0, "trigger");
  EXPECT(read_all(fd, data, 4000) == 10, "5 scans after the trigger");
  /* Continuous, cancelled. */
  fill_cmd(&cmd, 100000, 1, TRIG_NONE, 0);
  EXPECT(comedi_command(dev, &cmd) == 0, "continuous");
  sleep_s(0.05);
  EXPECT(comedi_poll(dev, 0) > 0, "poll %d", comedi_poll(dev, 0));
  EXPECT(comedi_cancel(dev, 0) == 0, "cancel");
  EXPECT(!(comedi_get_subdevice_flags(dev, 0) & SDF_BUSY), "cancelled");
  /* mmap of the buffer: what read() returns is there. */
  sampl_t* map = mmap(NULL, 20000, PROT_READ, MAP_SHARED, fd, 0);
  EXPECT(map != MAP_FAILED, "mmap: %s", strerror(errno));
  fill_cmd(&cmd, 100000, 1, TRIG_COUNT, 5000);
  EXPECT(comedi_command(dev, &cmd) == 0, "command for mmap");
  EXPECT(read_all(fd, data, 20000) == 10000, "5000 samples");
  if (map != MAP_FAILED) {
    EXPECT(memcmp(map, data, 10000) == 0, "mapped buffer = read data");
    EXPECT_ERRNO(comedi_set_buffer_size(dev, 0, 8192), EBUSY); /* mapped: no resize */
    munmap(map, 20000);
  }
  EXPECT(mmap(NULL, 4096, PROT_READ, MAP_SHARED, fd, 4096) == MAP_FAILED && errno == EINVAL,
         "an offset");
  /* An overflow: a 4 KiB buffer and a reader that sleeps; the data, then EPIPE. */
  EXPECT(comedi_set_buffer_size(dev, 0, 4096) == 4096, "buffer 4096");
  fill_cmd(&cmd, 10000, 1, TRIG_NONE, 0);
  EXPECT(comedi_command(dev, &cmd) == 0, "fast continuous");
  sleep_s(0.2);
  EXPECT(read_all(fd, data, sizeof data) == -EPIPE, "overflow: EPIPE");
  EXPECT(!(comedi_get_subdevice_flags(dev, 0) & SDF_BUSY), "not busy after the overflow");
  EXPECT(comedi_set_buffer_size(dev, 0, 2097152) == 2097152, "buffer back");
  /* AO commands are listed as the driver lists them and refused. */
  comedi_cmd ao;
  memset(&ao, 0, sizeof ao);
  unsigned ao_chan = CR_PACK(0, 0, 0);
  ao.subdev = 1;
  ao.start_src = TRIG_INT;
  ao.scan_begin_src = TRIG_TIMER;
  ao.scan_begin_arg = 100000;
  ao.convert_src = TRIG_NOW;
  ao.scan_end_src = TRIG_COUNT;
  ao.scan_end_arg = 1;
  ao.stop_src = TRIG_COUNT;
  ao.stop_arg = 10;
  ao.chanlist = &ao_chan;
  ao.chanlist_len = 1;
  EXPECT(comedi_command_test(dev, &ao) == 0, "AO command test");
  EXPECT_ERRNO(comedi_command(dev, &ao), EOPNOTSUPP);
}

static volatile sig_atomic_t g_alarms = 0;
static void on_alarm(int sig) {
  (void)sig;
  ++g_alarms;
}

/* A signal ends a blocking read that has nothing yet: EINTR, unless the handler is SA_RESTART
 * (then the read goes on and returns the data). */
static void test_signals(void) {
  const int fd = comedi_fileno(dev);
  comedi_cmd cmd;
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_alarm;
  sigaction(SIGALRM, &sa, NULL);
  fill_cmd(&cmd, 1000000, 1, TRIG_COUNT, 1);
  cmd.start_src = TRIG_INT; /* never triggered: nothing will come */
  EXPECT(comedi_command(dev, &cmd) == 0, "command");
  struct itimerval it = {{0, 0}, {0, 100000}};
  setitimer(ITIMER_REAL, &it, NULL);
  sampl_t s;
  const double t0 = mono();
  EXPECT_ERRNO((int)read(fd, &s, sizeof s), EINTR);
  EXPECT(g_alarms == 1 && mono() - t0 < 1.0, "interrupted after %.3f s", mono() - t0);
  EXPECT(comedi_cancel(dev, 0) == 0, "cancel");
  sa.sa_flags = SA_RESTART;
  sigaction(SIGALRM, &sa, NULL);
  fill_cmd(&cmd, 300000000, 1, TRIG_COUNT, 1); /* one scan, 0.3 s in */
  EXPECT(comedi_command(dev, &cmd) == 0, "command");
  setitimer(ITIMER_REAL, &it, NULL);
  EXPECT(read(fd, &s, sizeof s) == (ssize_t)sizeof s && g_alarms == 2,
         "SA_RESTART: the read went on (%d alarms)", (int)g_alarms);
  EXPECT(read(fd, &s, sizeof s) == 0, "then the end");
  signal(SIGALRM, SIG_DFL);
}

static void test_locks(void) {
  comedi_t* other = comedi_open("/dev/comedi0");
  EXPECT(other != NULL, "second open");
  if (other == NULL) return;
  EXPECT(comedi_lock(dev, 0) == 0, "lock");
  EXPECT_ERRNO(comedi_lock(dev, 0), EBUSY); /* locked already, even by this file */
  EXPECT(comedi_get_subdevice_flags(dev, 0) & SDF_LOCK_OWNER, "lock owner");
  EXPECT_ERRNO(comedi_lock(other, 0), EBUSY);
  lsampl_t v;
  EXPECT_ERRNO(comedi_data_read(other, 0, 0, 0, 0, &v), EACCES);
  EXPECT_ERRNO(comedi_unlock(other, 0), EACCES);
  EXPECT(comedi_data_read(dev, 0, 0, 0, 0, &v) == 1, "the owner reads");
  EXPECT(comedi_unlock(dev, 0) == 0, "unlock");
  EXPECT(comedi_data_read(other, 0, 0, 0, 0, &v) == 1, "unlocked");
  comedi_close(other);
}

/* A program that polls with non-blocking reads, never sleeping: its reads are what moves its
 * clock (in virtual time each is a bridge call), and the scans come as they are due. */
static void test_nonblocking_poll(void) {
  const int fd = comedi_fileno(dev);
  comedi_cmd cmd;
  fill_cmd(&cmd, 10000000, 1, TRIG_COUNT, 50); /* 50 scans at 100 Hz: 0.5 s */
  EXPECT(comedi_command(dev, &cmd) == 0, "command");
  fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
  const double t0 = mono();
  long total = 0, again = 0;
  char buf[4096];
  for (long i = 0; i < 100000000; ++i) {
    const ssize_t r = read(fd, buf, sizeof buf);
    if (r > 0) total += r;
    if (r == 0) break;
    if (r < 0 && errno != EAGAIN) break;
    if (r < 0) ++again;
  }
  const double took = mono() - t0;
  EXPECT(total == 100 && took >= 0.5 - 1e-3 && took < 0.6, "%ld bytes in %.4f s (%ld EAGAIN)",
         total, took, again);
  fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) & ~O_NONBLOCK);
}

int main(int argc, char** argv) {
  dev = comedi_open("/dev/comedi0");
  if (dev == NULL) {
    comedi_perror("/dev/comedi0");
    return 2;
  }
  if (argc > 1 && strcmp(argv[1], "--nonblocking-poll") == 0) {
    test_nonblocking_poll();
    printf("comedi_conformance --nonblocking-poll: %d checks, %d failed\n", g_checks, g_failed);
    return g_failed == 0 ? 0 : 1;
  }
  EXPECT(comedi_open("/dev/comedi7") == NULL && errno == ENOENT, "a board the rig lacks: %s",
         strerror(errno));
  test_board();
  test_single_readings();
  test_ao_and_dio();
  test_counter();
  test_errors();
  test_commands();
  test_signals();
  test_locks();
  comedi_close(dev);
  printf("comedi_conformance: %d checks, %d failed\n", g_checks, g_failed);
  return g_failed == 0 ? 0 : 1;
}
