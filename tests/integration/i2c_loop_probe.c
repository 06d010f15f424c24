// SPDX-License-Identifier: MIT
// Reads WHO_AM_I in a loop until a transfer fails, then prints the errno name and how long the
// failing call took, and the same for the two calls after it (a reconnect and its Hello), the
// second with another I2C_TIMEOUT. Used to check that a vanished or hung emulator never hangs a
// controller and that every call waits as long as its fd says.
// Usage: i2c_loop_probe TIMEOUT_10MS [LATER_TIMEOUT_10MS]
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

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int main(int argc, char** argv) {
  int fd = open("/dev/i2c-1", O_RDWR);
  if (fd < 0) {
    perror("open");
    return 2;
  }
  if (argc > 1) ioctl(fd, I2C_TIMEOUT, strtoul(argv[1], NULL, 10));
  ioctl(fd, I2C_SLAVE, 0x68);
  printf("ready\n");
  fflush(stdout);
  for (long i = 0;; i++) {
    union i2c_smbus_data data;
    struct i2c_smbus_ioctl_data args = {I2C_SMBUS_READ, 0x75, I2C_SMBUS_BYTE_DATA, &data};
    const double t0 = now();
    if (ioctl(fd, I2C_SMBUS, &args) != 0) {
      const int e = errno;
      printf("failed errno=%d (%s) after %.3f s, %ld good reads\n", e, strerror(e), now() - t0, i);
      for (int k = 1; k <= 2; k++) {
        if (k == 2 && argc > 2) ioctl(fd, I2C_TIMEOUT, strtoul(argv[2], NULL, 10));
        const double t1 = now();
        const int rc = ioctl(fd, I2C_SMBUS, &args);
        const int e2 = rc != 0 ? errno : 0;
        printf("then #%d errno=%d after %.3f s\n", k, e2, now() - t1);
      }
      fflush(stdout);
      return 0;
    }
    if (data.byte != 0x68) {
      printf("wrong value 0x%02x\n", data.byte);
      return 1;
    }
    usleep(1000);
  }
}
