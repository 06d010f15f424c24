// SPDX-License-Identifier: MIT
// Threads that open, use and close the emulated bus while the main thread returns from main():
// the run's end (the in-process engine writing its results, at exit) races their bridge calls.
// It must never hang, and the results must be written. Wall time (the threads really overlap).
#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <pthread.h>
#include <stdio.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

static void* churn(void* arg) {
  (void)arg;
  for (;;) {
    const int fd = open("/dev/i2c-1", O_RDWR);
    if (fd < 0) continue;
    ioctl(fd, I2C_SLAVE, 0x58);
    union i2c_smbus_data data;
    struct i2c_smbus_ioctl_data args = {I2C_SMBUS_READ, 13, I2C_SMBUS_BYTE_DATA, &data};
    ioctl(fd, I2C_SMBUS, &args);
    close(fd);
  }
  return NULL;
}

int main(void) {
  pthread_t t[4];
  for (int i = 0; i < 4; ++i) pthread_create(&t[i], NULL, churn, NULL);
  const struct timespec d = {0, 5000000};
  nanosleep(&d, NULL);
  printf("exit_race_probe: main returns\n");
  return 0;  // exit() while the threads are inside the bridge
}
