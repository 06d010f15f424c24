// SPDX-License-Identifier: MIT
// Virtual time under the seccomp bridge (docs/seccomp.md "Virtual time"), from a statically
// linked program: every clock it can read without a device is the run's, to the nanosecond.
// Under `hil run tests/integration/scenarios/probe.toml` (fixed cost: each served call adds
// --cost-ns C before it answers). Prints "ok NAME" or "not ok NAME: ..." per check and
// "N failure(s)", then reads the MD25 every 10 ms until SIGINT and exits 0.
//   seccomp_vtime_probe --cost-ns C [--then adjust|pause|sigsuspend]
//     adjust: asks to change the clock's status; pause, sigsuspend: waits for SIGINT that way
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <linux/futex.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/auxv.h>
#include <sys/ioctl.h>
#include <sys/select.h>
#include <sys/syscall.h>
#include <sys/sysinfo.h>
#include <sys/time.h>
#include <sys/times.h>
#include <sys/timex.h>
#include <time.h>
#include <unistd.h>

static int failures;
static volatile sig_atomic_t stop;

static void on_sigint(int sig) {
  (void)sig;
  stop = 1;
}

static void check(int ok, const char* name, const char* detail) {
  if (ok) {
    printf("ok %s\n", name);
  } else {
    printf("not ok %s: %s\n", name, detail);
    failures++;
  }
}

static int64_t now_on(clockid_t id) {
  struct timespec t;
  clock_gettime(id, &t);
  return (int64_t)t.tv_sec * 1000000000 + t.tv_nsec;
}

static int md25_revision(int fd) {
  unsigned char reg = 13, value = 0;
  struct i2c_msg m[2] = {{0x58, 0, 1, &reg}, {0x58, I2C_M_RD, 1, &value}};
  struct i2c_rdwr_ioctl_data d = {m, 2};
  return ioctl(fd, I2C_RDWR, &d) == 2 ? value : -1;
}

int main(int argc, char** argv) {
  int64_t c = 0;
  const char* then = "";
  for (int i = 1; i < argc; i++) {
    if (strcmp(argv[i], "--cost-ns") == 0 && i + 1 < argc) c = atoll(argv[++i]);
    if (strcmp(argv[i], "--then") == 0 && i + 1 < argc) then = argv[++i];
  }
  char d[200];
  signal(SIGINT, on_sigint);

  // The vDSO is gone: not named in the auxiliary vector, not mapped.
  int mapped = 0;
  FILE* maps = fopen("/proc/self/maps", "r");
  for (char line[512]; maps && fgets(line, sizeof line, maps);)
    mapped |= strstr(line, "[vdso]") != NULL || strstr(line, "[vvar]") != NULL;
  if (maps) fclose(maps);
  snprintf(d, sizeof d, "AT_SYSINFO_EHDR %#lx, mapped %d", getauxval(AT_SYSINFO_EHDR), mapped);
  check(getauxval(AT_SYSINFO_EHDR) == 0 && !mapped, "no vDSO", d);

  // Each clock read costs C; a sleep costs C and what it asked.
  const int64_t t0 = now_on(CLOCK_MONOTONIC), t1 = now_on(CLOCK_MONOTONIC);
  snprintf(d, sizeof d, "%lld ns", (long long)(t1 - t0));
  check(t1 - t0 == c, "a clock read costs the fixed cost", d);
  struct timespec ms = {0, 1000000};
  nanosleep(&ms, NULL);
  const int64_t t2 = now_on(CLOCK_MONOTONIC);
  snprintf(d, sizeof d, "%lld ns", (long long)(t2 - t1));
  check(t2 - t1 == 1000000 + 2 * c, "nanosleep(1 ms)", d);

  // A futex wait with a timeout, in one thread, is a sleep; a changed word is EAGAIN at once.
  uint32_t word = 7;
  struct timespec timeout = {0, 1000000};
  long r = syscall(SYS_futex, &word, FUTEX_WAIT_PRIVATE, 7, &timeout, NULL, 0);
  const int e = errno;
  const int64_t t3 = now_on(CLOCK_MONOTONIC);
  snprintf(d, sizeof d, "rc %ld errno %d, %lld ns", r, e, (long long)(t3 - t2));
  check(r == -1 && e == ETIMEDOUT && t3 - t2 == 1000000 + 2 * c, "futex wait, 1 ms timeout", d);
  r = syscall(SYS_futex, &word, FUTEX_WAIT_PRIVATE, 8, &timeout, NULL, 0);
  snprintf(d, sizeof d, "rc %ld errno %d", r, errno);
  check(r == -1 && errno == EAGAIN, "futex wait on a changed word", d);

  // select() with no files is a sleep.
  const int64_t t4 = now_on(CLOCK_MONOTONIC);
  struct timeval tv = {0, 1000};
  r = select(1, NULL, NULL, NULL, &tv);
  const int64_t t5 = now_on(CLOCK_MONOTONIC);
  snprintf(d, sizeof d, "rc %ld, %lld ns, left %ld us", r, (long long)(t5 - t4), (long)tv.tv_usec);
  check(r == 0 && t5 - t4 == 1000000 + 2 * c && tv.tv_usec == 0, "select(1, no sets, 1 ms)", d);

  // ntp_gettime (adjtimex), times, sysinfo: the run's clock too.
  const int64_t rt = now_on(CLOCK_REALTIME);
  struct ntptimeval ntv;
  const int state = ntp_gettime(&ntv);
  const int64_t ntp = (int64_t)ntv.time.tv_sec * 1000000000 + (int64_t)ntv.time.tv_usec * 1000;
  snprintf(d, sizeof d, "state %d, ntp - realtime %lld ns", state, (long long)(ntp - rt));
  check(state >= 0 && ntp - rt >= 0 && ntp - rt <= c + 1000, "ntp_gettime", d);
  const int64_t mono = now_on(CLOCK_MONOTONIC);
  const clock_t ticks = times(NULL);
  const int64_t tick_ns = 1000000000 / sysconf(_SC_CLK_TCK);
  snprintf(d, sizeof d, "%ld ticks at %lld ns", (long)ticks, (long long)mono);
  check((int64_t)ticks == (mono + c) / tick_ns, "times()", d);
  struct sysinfo si;
  sysinfo(&si);
  snprintf(d, sizeof d, "uptime %ld s at %lld ns", si.uptime, (long long)mono);
  check(si.uptime == (mono + 2 * c) / 1000000000 && si.totalram > 0, "sysinfo", d);

  // A CPU-time clock stays real (and the bridge's report notes it).
  struct timespec cpu;
  check(clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu) == 0, "CLOCK_PROCESS_CPUTIME_ID reads", "");

  // Not a clock: the kernel's EINVAL, and not a refusal.
  r = clock_nanosleep(99, 0, &ms, NULL);
  snprintf(d, sizeof d, "%ld", r);
  check(r == EINVAL, "clock_nanosleep on clock 99", d);

  printf("%d failure(s)\n", failures);
  fflush(stdout);

  if (strcmp(then, "adjust") == 0) {
    // Asks to set the status the clock already has (harmless if it were made): refused.
    struct timex tx = {0};
    adjtimex(&tx);
    tx.modes = ADJ_STATUS;
    r = adjtimex(&tx);
    printf("adjtimex(ADJ_STATUS): %ld %s\n", r, r < 0 ? strerror(errno) : "");
    fflush(stdout);
  }

  const int fd = open("/dev/i2c-1", O_RDWR);
  if (fd < 0 || md25_revision(fd) != 1) {
    perror("seccomp_vtime_probe: the MD25");
    return 1;
  }
  if (strcmp(then, "pause") == 0 || strcmp(then, "sigsuspend") == 0) {
    // A program that waits for its stop signal: it comes at the run's end, of virtual time.
    if (strcmp(then, "pause") == 0) {
      while (!stop) pause();
    } else {
      sigset_t block, none;
      sigemptyset(&block);
      sigaddset(&block, SIGINT);
      sigprocmask(SIG_BLOCK, &block, NULL);  // taken only inside sigsuspend
      sigemptyset(&none);
      while (!stop) sigsuspend(&none);
    }
    printf("stopped at %lld ns\n", (long long)now_on(CLOCK_MONOTONIC));
    return failures == 0 ? 0 : 1;
  }
  struct timespec next;
  clock_gettime(CLOCK_MONOTONIC, &next);
  while (!stop) {
    if (md25_revision(fd) != 1) return 1;
    next.tv_nsec += 10000000;
    if (next.tv_nsec >= 1000000000) {
      next.tv_nsec -= 1000000000;
      next.tv_sec++;
    }
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR && !stop) {
    }
  }
  return failures == 0 ? 0 : 1;
}
