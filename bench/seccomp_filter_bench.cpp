// SPDX-License-Identifier: MIT
// What a seccomp filter costs the system calls it lets through (docs/seccomp.md "Cost"), measured
// inside one process, before and after the filter is installed, so that no second process, no
// other binary and no other moment enters the ratio. Five variants, each in its own forked
// child, interleaved over several rounds:
//   control       the same procedure with no filter installed: the ratio's noise and bias
//   allow-all     one instruction, SECCOMP_RET_ALLOW: the kernel's constant-action cache then
//                 runs no filter code for any call; what is left is the slower system-call entry
//                 any filter gives a thread
//   fd test       the least a filter must do to find the files of the seccomp bridge: read and
//                 write tested by their fd (>= 1000), everything else allowed
//   hil (wall)    the filter the seccomp bridge installs in wall-clock time
//   hil (virtual) the filter of a virtual-time run (clock reads and waits trapped too)
// The calls: getpid (whose answer never depends on its arguments, so the kernel's constant-action
// cache can skip a filter that always allows it) and a 1-byte write + read on a pipe (fd < 1000:
// allowed, but only after the filter has looked at the fd).
// The hil filters' trapped calls would go to a listener; none is attached here, so they would
// fail with ENOSYS; the measured loops make none of them.
// Usage: seccomp_filter_bench [ROUNDS]   (default 7)
#include <linux/filter.h>
#include <linux/seccomp.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bridge/seccomp/supervisor.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double per_call_us(Clock::time_point from, int n) {
  return std::chrono::duration<double, std::micro>(Clock::now() - from).count() / n;
}

double getpid_us(int n) {
  const auto t = Clock::now();
  for (int i = 0; i < n; ++i) ::syscall(SYS_getpid);
  return per_call_us(t, n);
}

double pipe_us(int n) {
  int p[2];
  if (::pipe(p) != 0) return -1;
  char c = 1;
  const auto t = Clock::now();
  for (int i = 0; i < n; ++i) {
    if (::write(p[1], &c, 1) != 1 || ::read(p[0], &c, 1) != 1) return -1;
  }
  const double us = per_call_us(t, n);
  ::close(p[0]);
  ::close(p[1]);
  return us;
}

struct Costs {
  double getpid = 1e9, pipe = 1e9;
};

/// The best of three loops of each call: the least disturbed figure; negative if a call did not
/// answer as it should (then the figure would not be the call's cost).
Costs measure() {
  Costs c;
  for (int k = 0; k < 3; ++k) {
    c.getpid = std::min(c.getpid, getpid_us(50000));
    c.pipe = std::min(c.pipe, pipe_us(20000));
  }
  if (::syscall(SYS_getpid) != ::getpid()) c.getpid = -1;
  return c;
}

struct Variant {
  const char* name;
  std::vector<sock_filter> code;  ///< empty: the control, nothing installed
};

std::vector<Variant> variants() {
  constexpr std::uint32_t kNr = offsetof(seccomp_data, nr);
  constexpr std::uint32_t kArg0 = offsetof(seccomp_data, args);
  std::vector<sock_filter> fd_test{
      BPF_STMT(BPF_LD | BPF_W | BPF_ABS, kNr),
      BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, SYS_read, 2, 0),
      BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, SYS_write, 1, 0),
      BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_ALLOW),
      BPF_STMT(BPF_LD | BPF_W | BPF_ABS, kArg0),
      BPF_JUMP(BPF_JMP | BPF_JGE | BPF_K, 1000, 0, 1),
      BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_ERRNO | 38),
      BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_ALLOW),
  };
  return {{"control", {}},
          {"allow-all", {BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_ALLOW)}},
          {"fd test", fd_test},
          {"hil (wall)", hil::bridge::seccomp::filter_program(false)},
          {"hil (virtual)", hil::bridge::seccomp::filter_program(true)}};
}

/// In a forked child: the calls' cost without, then with the variant's filter; the two ratios
/// through `out`. False if the child could not measure.
bool run_child(const Variant& v, double ratios[2]) {
  int p[2];
  if (::pipe(p) != 0) return false;
  const pid_t pid = ::fork();
  if (pid < 0) return false;
  if (pid == 0) {
    ::close(p[0]);
    measure();  // warm the loops and the pages they touch
    const Costs before = measure();
    if (!v.code.empty()) {
      sock_fprog prog{static_cast<unsigned short>(v.code.size()),
                      const_cast<sock_filter*>(v.code.data())};
      if (::prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0 ||
          ::syscall(SYS_seccomp, SECCOMP_SET_MODE_FILTER, 0, &prog) != 0) {
        std::perror("seccomp_filter_bench: seccomp");
        ::_exit(2);
      }
    }
    const Costs after = measure();
    const double r[2] = {after.getpid / before.getpid, after.pipe / before.pipe};
    const bool ok = before.pipe > 0 && after.pipe > 0 && before.getpid > 0 && after.getpid > 0 &&
                    ::write(p[1], r, sizeof r) == static_cast<ssize_t>(sizeof r);
    if (!ok) {
      constexpr char kWhy[] = "seccomp_filter_bench: a measured call failed or answered wrongly\n";
      if (::write(STDERR_FILENO, kWhy, sizeof kWhy - 1) < 0) {
      }
    }
    ::syscall(SYS_exit, ok ? 0 : 3);  // (the virtual-time filter traps exit_group)
  }
  ::close(p[1]);
  const bool got = ::read(p[0], ratios, 2 * sizeof(double)) == 2 * sizeof(double);
  ::close(p[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    std::fprintf(stderr, "seccomp_filter_bench: the %s child %s %d\n", v.name,
                 WIFEXITED(status) ? "exited with status" : "was killed by signal",
                 WIFEXITED(status) ? WEXITSTATUS(status) : WTERMSIG(status));
  return got && WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  long rounds = 7;
  char* end = nullptr;
  if (argc > 1) rounds = std::strtol(argv[1], &end, 10);
  if (argc > 2 || (argc > 1 && (*argv[1] == '\0' || *end != '\0')) || rounds < 1 || rounds > 1000) {
    std::fprintf(stderr, "usage: seccomp_filter_bench [ROUNDS, 1 to 1000]\n");
    return 2;
  }
  const auto vs = variants();
  std::vector<std::vector<double>> getpid(vs.size()), pipe(vs.size());
  for (long r = 0; r < rounds; ++r) {
    for (std::size_t i = 0; i < vs.size(); ++i) {
      double ratio[2];
      if (!run_child(vs[i], ratio)) {
        std::fprintf(stderr, "seccomp_filter_bench: the %s child failed\n", vs[i].name);
        return 1;
      }
      getpid[i].push_back(ratio[0]);
      pipe[i].push_back(ratio[1]);
    }
  }
  std::printf("with / without the filter, one process, median (range) of %ld rounds:\n", rounds);
  for (std::size_t i = 0; i < vs.size(); ++i) {
    const auto [g0, g1] = std::minmax_element(getpid[i].begin(), getpid[i].end());
    const auto [p0, p1] = std::minmax_element(pipe[i].begin(), pipe[i].end());
    std::printf("  %-14s %3zu insns  getpid %.3f (%.3f-%.3f)  pipe write+read %.3f (%.3f-%.3f)\n",
                vs[i].name, vs[i].code.size(), median(getpid[i]), *g0, *g1, median(pipe[i]), *p0,
                *p1);
  }
  return 0;
}
