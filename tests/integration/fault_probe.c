// SPDX-License-Identifier: MIT
// Reads one register of one I2C address every PERIOD_MS, COUNT times, the way a C controller's
// loop would (I2C_RDWR: pointer write, repeated START, one byte read), and prints one line per
// read: the monotonic time it started at, its result (the byte, or the errno name) and how long
// the call took. With TIMEOUT_10MS it first sets the fd's I2C_TIMEOUT. libc and UAPI only.
//   fault_probe ADDR REG PERIOD_MS COUNT [TIMEOUT_10MS]
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

static double now_ms(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec * 1e3 + (double)t.tv_nsec * 1e-6;
}

int main(int argc, char** argv) {
  if (argc < 5) {
    fprintf(stderr, "usage: fault_probe ADDR REG PERIOD_MS COUNT [TIMEOUT_10MS]\n");
    return 2;
  }
  const unsigned addr = (unsigned)strtoul(argv[1], NULL, 0);
  unsigned char reg = (unsigned char)strtoul(argv[2], NULL, 0);
  const long period_ms = strtol(argv[3], NULL, 0);
  const long count = strtol(argv[4], NULL, 0);
  int fd = open("/dev/i2c-1", O_RDWR);
  if (fd < 0) {
    perror("open /dev/i2c-1");
    return 1;
  }
  if (argc > 5 && ioctl(fd, I2C_TIMEOUT, strtoul(argv[5], NULL, 0)) != 0) {
    perror("I2C_TIMEOUT");
    return 1;
  }
  struct timespec next;
  clock_gettime(CLOCK_MONOTONIC, &next);
  const double start = now_ms();
  for (long i = 0; i < count; i++) {
    unsigned char value = 0;
    struct i2c_msg msgs[2] = {{(unsigned short)addr, 0, 1, &reg},
                              {(unsigned short)addr, I2C_M_RD, 1, &value}};
    struct i2c_rdwr_ioctl_data rdwr = {msgs, 2};
    const double t0 = now_ms();
    const int rc = ioctl(fd, I2C_RDWR, &rdwr);
    const int err = errno;
    const double took = now_ms() - t0;
    if (rc == 2)
      printf("t=%.3f ok 0x%02x took=%.3f\n", t0 - start, value, took);
    else
      printf("t=%.3f err %s took=%.3f\n", t0 - start, strerrorname_np(err), took);
    fflush(stdout);
    next.tv_nsec += period_ms * 1000000L;
    while (next.tv_nsec >= 1000000000L) {
      next.tv_nsec -= 1000000000L;
      next.tv_sec++;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL);
  }
  close(fd);
  return 0;
}
