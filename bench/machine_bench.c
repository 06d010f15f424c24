// SPDX-License-Identifier: MIT
// What this machine charges for the operations a campaign's run is made of, so that the
// campaign figures (bench/campaign_bench.py, docs/campaigns.md "Performance") can be read
// against it: a process start (fork + exit; vfork + exec + exit of /bin/true), a first touch of
// a fresh page, and a wake-up of a sleeping thread; each process operation alone and with two
// of it at once (its throughput ratio on two cores: 2.0 when the operations do not contend),
// beside the same ratio for a loop of arithmetic.
//
// Usage: machine_bench [--json]
#define _GNU_SOURCE
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

enum { kForks = 400, kSpawns = 300, kPages = 4096, kWakes = 20000 };

static void forks(void) {
  for (int i = 0; i < kForks; ++i) {
    const pid_t p = fork();
    if (p == 0) _exit(0);
    if (p > 0) waitpid(p, NULL, 0);
  }
}

static void spawns(void) {
  char* argv[] = {"/bin/true", NULL};
  for (int i = 0; i < kSpawns; ++i) {
    const pid_t p = vfork();
    if (p == 0) {
      execv(argv[0], argv);
      _exit(127);
    }
    if (p > 0) waitpid(p, NULL, 0);
  }
}

static void touches(void) {
  for (int round = 0; round < 4; ++round) {
    const size_t bytes = (size_t)kPages * 4096;
    char* p = mmap(NULL, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) exit(2);
    for (size_t i = 0; i < bytes; i += 4096) p[i] = 1;
    munmap(p, bytes);
  }
}

static volatile double g_sink;
static void arithmetic(void) {
  double x = 0;
  for (long i = 0; i < 100000000L; ++i) x += (double)i * 1e-9;
  g_sink = x;
}

/// Seconds for `f` alone, and for two processes doing `f` at once.
static void alone_and_two(void (*f)(void), double* alone, double* two) {
  double t = now_s();
  f();
  *alone = now_s() - t;
  t = now_s();
  const pid_t other = fork();
  if (other == 0) {
    f();
    _exit(0);
  }
  f();
  waitpid(other, NULL, 0);
  *two = now_s() - t;
}

static int g_ping[2], g_pong[2];
static void* echo(void* unused) {
  (void)unused;
  char c;
  for (int i = 0; i < kWakes; ++i)
    if (read(g_ping[0], &c, 1) != 1 || write(g_pong[1], &c, 1) != 1) break;
  return NULL;
}

int main(int argc, char** argv) {
  const int json = argc > 1 && strcmp(argv[1], "--json") == 0;
  double fa, f2, sa, s2, ta, t2, aa, a2;
  alone_and_two(arithmetic, &aa, &a2);
  alone_and_two(forks, &fa, &f2);
  alone_and_two(spawns, &sa, &s2);
  alone_and_two(touches, &ta, &t2);
  // A round trip between two threads: two wake-ups of a sleeping thread.
  if (pipe(g_ping) != 0 || pipe(g_pong) != 0) return 2;
  pthread_t thread;
  pthread_create(&thread, NULL, echo, NULL);
  char c = 0;
  double t = now_s();
  for (int i = 0; i < kWakes; ++i)
    if (write(g_ping[1], &c, 1) != 1 || read(g_pong[0], &c, 1) != 1) break;
  const double wake_us = (now_s() - t) / (2.0 * kWakes) * 1e6;
  pthread_join(thread, NULL);

  const double fork_ms = fa / kForks * 1e3, spawn_ms = sa / kSpawns * 1e3;
  const double page_us = ta / (4.0 * kPages) * 1e6;
  if (json) {
    printf(
        "{\"fork_exit_ms\": %.4f, \"fork_exit_two_ratio\": %.3f, \"spawn_true_ms\": %.4f, "
        "\"spawn_true_two_ratio\": %.3f, \"first_touch_us\": %.3f, \"first_touch_two_ratio\": "
        "%.3f, \"thread_wake_us\": %.3f, \"arithmetic_two_ratio\": %.3f}\n",
        fork_ms, 2 * fa / f2, spawn_ms, 2 * sa / s2, page_us, 2 * ta / t2, wake_us, 2 * aa / a2);
    return 0;
  }
  printf("machine: arithmetic, two at once: %.2fx the throughput of one\n", 2 * aa / a2);
  printf("machine: fork + exit %.3f ms; two at once: %.2fx\n", fork_ms, 2 * fa / f2);
  printf("machine: vfork + exec + exit of /bin/true %.3f ms; two at once: %.2fx\n", spawn_ms,
         2 * sa / s2);
  printf("machine: first touch of a fresh 4 KiB page %.2f us; two at once: %.2fx\n", page_us,
         2 * ta / t2);
  printf("machine: wake-up of a sleeping thread (pipe round trip / 2) %.2f us\n", wake_us);
  return 0;
}
