// SPDX-License-Identifier: MIT
// A multi-threaded controller for virtual time (docs/virtual-time.md "Threads"), libc + pthreads
// only, as users write them:
//   threads_probe --telemetry     a 20 ms I2C control loop (clock_nanosleep TIMER_ABSTIME) and a
//                                 telemetry thread that waits on a condition variable with a
//                                 timeout, prints, and sleeps; the loop signals it every 5 cycles.
//                                 Ends on SIGINT: the loop stops the telemetry thread and joins it.
//   threads_probe --semaphore     a second thread waits on a semaphore the main thread posts after
//                                 a sleep: a futex wait the bridge does not schedule (refused).
//   threads_probe --deadlock      two threads each wait for the other's condition: refused.
//   threads_probe --pipe          a second thread reads a pipe a child process writes 0.5 s of wall
//                                 time later (real I/O: the bridge says virtual time waits for it),
//                                 then runs until SIGINT.
//   threads_probe --reuse         one worker after another, each joined; libc reuses a joined
//                                 thread's handle, and each join must wait for its own worker
//                                 (which sleeps 10 ms and reads the MD25), then runs until SIGINT.
//   threads_probe --two-loops     the 20 ms control loop (MD25 register 13) and a second thread
//                                 that reads register 10 three times back to back, then sleeps
//                                 7 ms, over and over; ends on SIGINT (loop faults act on each
//                                 thread's own first call after its own wait).
//   threads_probe --poll          a helper thread reads the clock before the control thread has
//                                 opened a device (during its first sleep), then waits in poll()
//                                 and select() timeouts and prints; the control thread runs a 20 ms
//                                 I2C loop until SIGINT.
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <poll.h>
#include <pthread.h>
#include <semaphore.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/select.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static volatile sig_atomic_t stop;
static void on_sigint(int sig) {
  (void)sig;
  stop = 1;
}

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t wake = PTHREAD_COND_INITIALIZER;
static long cycles, signalled, timeouts;
static int quit;

static double mono(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static int md25_revision(int fd) {
  union i2c_smbus_data data;
  struct i2c_smbus_ioctl_data args = {I2C_SMBUS_READ, 13, I2C_SMBUS_BYTE_DATA, &data};
  if (ioctl(fd, I2C_SMBUS, &args) != 0) return -1;
  return data.byte;
}

static void add_ns(struct timespec* t, long ns) {
  t->tv_nsec += ns;
  while (t->tv_nsec >= 1000000000) {
    t->tv_nsec -= 1000000000;
    t->tv_sec++;
  }
}

/// /dev/i2c-1 with the MD25 (0x58) selected, or -1 (after saying why).
static int open_md25(void) {
  const int fd = open("/dev/i2c-1", O_RDWR);
  if (fd < 0 || ioctl(fd, I2C_SLAVE, 0x58) != 0) {
    perror("threads_probe: /dev/i2c-1");
    return -1;
  }
  return fd;
}

static void* telemetry(void* arg) {
  (void)arg;
  pthread_setname_np(pthread_self(), "telemetry");
  for (;;) {
    pthread_mutex_lock(&lock);
    struct timespec deadline;
    clock_gettime(CLOCK_REALTIME, &deadline);  // the default clock of a condition variable
    add_ns(&deadline, 50000000);
    const int r = pthread_cond_timedwait(&wake, &lock, &deadline);
    if (r == ETIMEDOUT)
      timeouts++;
    else
      signalled++;
    const long seen = cycles;
    const int done = quit;
    pthread_mutex_unlock(&lock);
    printf("telemetry t=%.6f cycles=%ld %s\n", mono(), seen,
           r == ETIMEDOUT ? "timeout" : "signalled");
    if (done) return NULL;
    usleep(30000);
  }
}

/// The 20 ms control loop until SIGINT: read the MD25, run `each` (without one: count the cycle),
/// sleep to the next period. 0, or -1 if a read failed.
static int control_loop(int fd, void (*each)(void)) {
  struct timespec next;
  clock_gettime(CLOCK_MONOTONIC, &next);
  while (!stop) {
    if (md25_revision(fd) < 0) {
      perror("threads_probe: MD25");
      return -1;
    }
    if (each != NULL)
      each();
    else
      cycles++;
    add_ns(&next, 20000000);
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL);
  }
  return 0;
}

/// Counts the cycle and wakes the telemetry thread every 5th.
static void wake_telemetry(void) {
  pthread_mutex_lock(&lock);
  if (++cycles % 5 == 0) pthread_cond_signal(&wake);
  pthread_mutex_unlock(&lock);
}

static int run_telemetry(void) {
  const int fd = open_md25();
  if (fd < 0) return 2;
  pthread_t t;
  pthread_create(&t, NULL, telemetry, NULL);
  if (control_loop(fd, wake_telemetry) != 0) return 4;
  pthread_mutex_lock(&lock);
  quit = 1;
  pthread_cond_signal(&wake);
  pthread_mutex_unlock(&lock);
  pthread_join(t, NULL);
  printf(
      "threads_probe: %ld cycles, telemetry woke %ld times signalled and %ld by timeout, t=%.6f\n",
      cycles, signalled, timeouts, mono());
  return 0;
}

static sem_t ready;
static void* poster(void* arg) {
  (void)arg;
  sem_wait(&ready);  // the main thread posts it after its sleep
  return NULL;
}

static int run_semaphore(void) {
  sem_init(&ready, 0, 0);
  pthread_t t;
  pthread_create(&t, NULL, poster, NULL);
  struct timespec d = {0, 10000000};
  nanosleep(&d, NULL);
  sem_post(&ready);
  pthread_join(t, NULL);
  printf("threads_probe: the semaphore wait was not refused\n");
  return 0;
}

static pthread_cond_t a_done = PTHREAD_COND_INITIALIZER, b_done = PTHREAD_COND_INITIALIZER;
static void* waits_for_a(void* arg) {
  (void)arg;
  pthread_mutex_lock(&lock);
  pthread_cond_wait(&a_done, &lock);  // nobody signals it
  pthread_mutex_unlock(&lock);
  return NULL;
}

static int run_deadlock(void) {
  // Not a whole line, so still in stdio's buffer when the bridge stops the program: it must
  // still reach the user.
  printf("threads_probe: two threads about to wait for each other");
  pthread_t t;
  pthread_create(&t, NULL, waits_for_a, NULL);
  pthread_mutex_lock(&lock);
  pthread_cond_wait(&b_done, &lock);  // nor this one
  pthread_mutex_unlock(&lock);
  printf("threads_probe: the deadlock was not refused\n");
  return 0;
}

static int bus_fd = -1;
static volatile int worker_done[8];
static void* worker(void* arg) {
  const long i = (long)arg;
  struct timespec d = {0, 10000000};
  nanosleep(&d, NULL);
  if (md25_revision(bus_fd) < 0) return (void*)1;
  worker_done[i] = 1;
  return NULL;
}

static int run_reuse(void) {
  bus_fd = open_md25();
  if (bus_fd < 0) return 2;
  pthread_t previous = 0;
  int reused = 0;
  const double start = mono();
  for (long i = 0; i < 8; ++i) {
    pthread_t t;
    pthread_create(&t, NULL, worker, (void*)i);
    if (i > 0 && pthread_equal(t, previous)) reused++;
    previous = t;
    void* result = NULL;
    pthread_join(t, &result);
    if (!worker_done[i] || result != NULL) {
      printf("threads_probe: the join of worker %ld returned before it ended\n", i);
      return 3;
    }
  }
  printf("threads_probe: 8 workers joined, %d handle(s) reused, in %.6f s\n", reused,
         mono() - start);
  while (!stop) {
    struct timespec d = {0, 20000000};
    nanosleep(&d, NULL);
  }
  return 0;
}

static int pipe_fds[2];
static char pipe_got[16];
static void* pipe_reader(void* arg) {
  (void)arg;
  const ssize_t n = read(pipe_fds[0], pipe_got, sizeof pipe_got - 1);
  if (n > 0) pipe_got[n] = '\0';
  return NULL;
}

static int run_pipe(void) {
  bus_fd = open_md25();
  if (bus_fd < 0) return 2;
  if (pipe(pipe_fds) != 0) {
    perror("threads_probe: pipe");
    return 2;
  }
  const pid_t writer = fork();
  if (writer == 0) {
    const struct timespec half = {0, 500000000};
    syscall(SYS_nanosleep, &half, NULL);  // wall time, whatever the bridge serves
    if (write(pipe_fds[1], "data", 4) != 4) _exit(1);
    _exit(0);
  }
  pthread_t t;
  pthread_create(&t, NULL, pipe_reader, NULL);
  while (!stop) {
    if (md25_revision(bus_fd) < 0) return 4;
    struct timespec d = {0, 20000000};
    nanosleep(&d, NULL);
  }
  pthread_join(t, NULL);
  waitpid(writer, NULL, 0);
  printf("threads_probe: the reader got \"%s\"\n", pipe_got);
  return 0;
}

static volatile int helper_read_clock;
static void* poller(void* arg) {
  (void)arg;
  const double t0 = mono();  // the first bridge call of the process: this thread's, not main's
  helper_read_clock = 1;
  for (int i = 0; !__atomic_load_n(&quit, __ATOMIC_ACQUIRE); i++) {
    const double before = mono();
    if (i % 2 == 0) {
      poll(NULL, 0, 15);
    } else {
      struct timeval tv = {0, 25000};
      select(0, NULL, NULL, NULL, &tv);
    }
    printf("worker %s t=%.6f waited %.6f (first clock read at %.6f)\n",
           i % 2 == 0 ? "poll" : "select", mono(), mono() - before, t0);
  }
  return NULL;
}

static int run_poll(void) {
  pthread_t t;
  pthread_create(&t, NULL, poller, NULL);
  // A new thread starts at its creator's next wait: this sleep lets the helper read the clock
  // before this thread has opened a device.
  struct timespec d = {0, 5000000};
  nanosleep(&d, NULL);
  if (!helper_read_clock) {
    fprintf(stderr,
            "threads_probe: the helper did not run during the control thread's first sleep\n");
    return 5;
  }
  const int fd = open_md25();
  if (fd < 0) return 2;
  if (control_loop(fd, NULL) != 0) return 4;
  __atomic_store_n(&quit, 1, __ATOMIC_RELEASE);
  pthread_join(t, NULL);
  printf("threads_probe: %ld cycles with a poll/select thread, t=%.6f\n", cycles, mono());
  return 0;
}

static void* second_loop(void* arg) {
  const int fd = *(const int*)arg;
  union i2c_smbus_data data;
  struct i2c_smbus_ioctl_data args = {I2C_SMBUS_READ, 10, I2C_SMBUS_BYTE_DATA, &data};
  while (!__atomic_load_n(&quit, __ATOMIC_ACQUIRE)) {
    for (int i = 0; i < 3; i++) ioctl(fd, I2C_SMBUS, &args);
    usleep(7000);
  }
  return NULL;
}

static int run_two_loops(void) {
  static int fd;
  fd = open_md25();
  if (fd < 0) return 2;
  pthread_t t;
  if (pthread_create(&t, NULL, second_loop, &fd) != 0) return 3;
  if (control_loop(fd, NULL) != 0) return 4;
  __atomic_store_n(&quit, 1, __ATOMIC_RELEASE);
  pthread_join(t, NULL);
  printf("threads_probe: %ld cycles beside a second I2C thread\n", cycles);
  return 0;
}

int main(int argc, char** argv) {
  setvbuf(stdout, NULL, _IOLBF, 0);
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_sigint;
  sigaction(SIGINT, &sa, NULL);
  if (argc > 1 && strcmp(argv[1], "--telemetry") == 0) return run_telemetry();
  if (argc > 1 && strcmp(argv[1], "--semaphore") == 0) return run_semaphore();
  if (argc > 1 && strcmp(argv[1], "--deadlock") == 0) return run_deadlock();
  if (argc > 1 && strcmp(argv[1], "--reuse") == 0) return run_reuse();
  if (argc > 1 && strcmp(argv[1], "--pipe") == 0) return run_pipe();
  if (argc > 1 && strcmp(argv[1], "--poll") == 0) return run_poll();
  if (argc > 1 && strcmp(argv[1], "--two-loops") == 0) return run_two_loops();
  fprintf(
      stderr,
      "usage: threads_probe --telemetry | --semaphore | --deadlock | --reuse | --pipe | --poll | "
      "--two-loops\n");
  return 64;
}
