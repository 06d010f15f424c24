// SPDX-License-Identifier: MIT
// The price of the seccomp bridge, in one process: one emulated I2C_RDWR register read (MD25
// register 13 on bus 1 of scenarios/md25_bench.toml) timed over N calls, beside what the
// machine's own round trips cost here — a socketpair round trip to a forked echo process — and
// two system calls the filter does not trap (getpid, and a 1-byte write+read on a pipe), whose
// cost with and without the filter shows its overhead on everything else. Built twice
// (bench/CMakeLists.txt): dynamically (served by the preload) and -static (served by the
// seccomp bridge); bench/run_seccomp_bench.sh runs them. Usage: seccomp_bench [N] [--no-device]
// Prints one line of key=value pairs (microseconds per call).
#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static double now_us(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec / 1e3;
}

static double getpid_us(int n) {
  const double t0 = now_us();
  for (int i = 0; i < n; i++) syscall(SYS_getpid);
  return (now_us() - t0) / n;
}

static double pipe_us(int n) {
  int p[2];
  if (pipe(p) != 0) return -1;
  char c = 'x';
  const double t0 = now_us();
  for (int i = 0; i < n; i++)
    if (write(p[1], &c, 1) != 1 || read(p[0], &c, 1) != 1) return -1;
  const double us = (now_us() - t0) / n;
  close(p[0]);
  close(p[1]);
  return us;
}

static double socketpair_us(int n) {
  int s[2];
  if (socketpair(AF_UNIX, SOCK_STREAM, 0, s) != 0) return -1;
  const pid_t echo = fork();
  if (echo == 0) {
    char c;
    close(s[0]);
    while (read(s[1], &c, 1) == 1)
      if (write(s[1], &c, 1) != 1) break;
    _exit(0);
  }
  close(s[1]);
  char c = 'x';
  const double t0 = now_us();
  for (int i = 0; i < n; i++)
    if (write(s[0], &c, 1) != 1 || read(s[0], &c, 1) != 1) return -1;
  const double us = (now_us() - t0) / n;
  close(s[0]);
  waitpid(echo, NULL, 0);
  return us;
}

int main(int argc, char** argv) {
  const int n = argc > 1 ? atoi(argv[1]) : 20000;
  const int device = !(argc > 2 && strcmp(argv[2], "--no-device") == 0);
  double transfer = -1;
  if (device) {
    const int fd = open("/dev/i2c-1", O_RDWR);
    if (fd < 0) {
      perror("seccomp_bench: open /dev/i2c-1");
      return 1;
    }
    unsigned char reg = 13, value = 0;
    struct i2c_msg msgs[2] = {{.addr = 0x58, .flags = 0, .len = 1, .buf = &reg},
                              {.addr = 0x58, .flags = I2C_M_RD, .len = 1, .buf = &value}};
    struct i2c_rdwr_ioctl_data data = {.msgs = msgs, .nmsgs = 2};
    const double t0 = now_us();
    for (int i = 0; i < n; i++) {
      if (ioctl(fd, I2C_RDWR, &data) != 2 || value != 1) {
        fprintf(stderr, "seccomp_bench: transfer %d failed\n", i);
        return 1;
      }
    }
    transfer = (now_us() - t0) / n;
  }
  const double g = getpid_us(n * 10), p = pipe_us(n * 10), s = socketpair_us(n);
  printf("transfer=%.2f socketpair=%.2f getpid=%.4f pipe=%.4f\n", transfer, s, g, p);
  return 0;
}
