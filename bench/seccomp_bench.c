// SPDX-License-Identifier: MIT
// One emulated I2C_RDWR register read (MD25 register 13 on bus 1 of scenarios/md25_bench.toml),
// timed over N calls, and one ioctl(FIONREAD) on a pipe as the machine's baseline in the same
// process. Built twice (bench/CMakeLists.txt): dynamically (served by the preload) and -static
// (served by the seccomp bridge); bench/run_seccomp_bench.sh runs both against one hil serve and
// prints the ratio. Usage: seccomp_bench [N]
#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

static double now_us(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec / 1e3;
}

int main(int argc, char** argv) {
  const int n = argc > 1 ? atoi(argv[1]) : 20000;
  const int fd = open("/dev/i2c-1", O_RDWR);
  if (fd < 0) {
    perror("seccomp_bench: open /dev/i2c-1");
    return 1;
  }
  int p[2];
  if (pipe(p) != 0) return 1;
  unsigned char reg = 13, value = 0;
  struct i2c_msg msgs[2] = {{.addr = 0x58, .flags = 0, .len = 1, .buf = &reg},
                            {.addr = 0x58, .flags = I2C_M_RD, .len = 1, .buf = &value}};
  struct i2c_rdwr_ioctl_data data = {.msgs = msgs, .nmsgs = 2};
  double t0 = now_us();
  for (int i = 0; i < n; i++) {
    int avail = 0;
    if (ioctl(p[0], FIONREAD, &avail) != 0) return 1;
  }
  const double baseline = (now_us() - t0) / n;
  t0 = now_us();
  for (int i = 0; i < n; i++) {
    if (ioctl(fd, I2C_RDWR, &data) != 2 || value != 1) {
      fprintf(stderr, "seccomp_bench: transfer %d failed\n", i);
      return 1;
    }
  }
  const double transfer = (now_us() - t0) / n;
  printf("%s: %d transfers, %.2f us each; ioctl(FIONREAD) on a pipe %.3f us; ratio %.0f\n", argv[0],
         n, transfer, baseline, transfer / baseline);
  return 0;
}
