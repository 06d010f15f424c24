// SPDX-License-Identifier: MIT
// Cost of one comedi_data_read (AI channel 0 of /dev/comedi0, the emulated PCI-6221: one
// COMEDI_INSN ioctl through comedilib) against one real ioctl system call on /dev/null, measured
// in the same run and interleaved in batches so both see the same machine. Run under `hil run`
// against scenarios/daq_bench.toml (any engine, any time mode). Times are CPU time of the process
// (CLOCK_PROCESS_CPUTIME_ID, real in virtual-time mode too), so both paths are charged what they
// cost.
#include <comedilib.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

static double cpu_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e9 + t.tv_nsec;
}

static int cmp(const void* a, const void* b) {
  const double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

int main(int argc, char** argv) {
  const int batches = argc > 1 ? atoi(argv[1]) : 40, per = 5000;
  comedi_t* dev = comedi_open("/dev/comedi0");
  const int null = open("/dev/null", O_RDWR);
  lsampl_t v = 0;
  if (dev == NULL || null < 0 || comedi_data_read(dev, 0, 0, 0, AREF_GROUND, &v) != 1) {
    comedi_perror("comedi_read_bench");
    return 2;
  }
  double* rd = malloc(sizeof(double) * batches);
  double* sys = malloc(sizeof(double) * batches);
  int n = 0;
  for (int b = 0; b < batches; ++b) {
    double t0 = cpu_ns();
    for (int i = 0; i < per; ++i) comedi_data_read(dev, 0, 0, 0, AREF_GROUND, &v);
    rd[b] = (cpu_ns() - t0) / per;
    t0 = cpu_ns();
    for (int i = 0; i < per; ++i)
      n += ioctl(null, FIONREAD, &n) == 0;  // ENOTTY: one real system call
    sys[b] = (cpu_ns() - t0) / per;
  }
  qsort(rd, batches, sizeof(double), cmp);
  qsort(sys, batches, sizeof(double), cmp);
  const double r = rd[batches / 2], s = sys[batches / 2];
  printf("comedi_data_read (ai0 = %u): %.0f ns median of %d batches of %d\n", (unsigned)v, r,
         batches, per);
  printf("ioctl(/dev/null) system call:     %.0f ns\n", s);
  printf("ratio comedi_data_read / ioctl: %.2f\n", r / s);
  return 0;
}
