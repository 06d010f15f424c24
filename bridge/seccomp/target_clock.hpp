// SPDX-License-Identifier: MIT
// Virtual time for a program under the seccomp bridge (docs/seccomp.md "Virtual time"). The
// program's clock is the run's: its clock reads and sleeps are trapped system calls, served from
// a VirtualClock as the preload serves them; its device calls are stamped with that clock; the
// stop signals come at the run's virtual end. The vDSO, whose clock functions no seccomp filter
// sees, is hidden from the program at its exec (hide_vdso): its libc then makes the system call.
// One thread: a program that starts another thread or process is refused (the run is INVALID).
#pragma once

#include <sys/types.h>
#include <time.h>

#include <chrono>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "bridge/transport.hpp"
#include "bridge/virtual_clock.hpp"

namespace hil::bridge::seccomp {

/// In the parent, with `pid` stopped by ptrace just after its execve (PTRACE_TRACEME in the
/// child): makes the AT_SYSINFO_EHDR entry of its auxiliary vector AT_IGNORE, so its libc (glibc,
/// musl, Go's runtime) finds no vDSO and reads the clocks with system calls. Returns 0 or an
/// errno, with `error` saying what failed. The caller detaches.
int hide_vdso(pid_t pid, std::string& error);

/// What a signal sent to `pid` would do now (from /proc/PID/status), or with `blocked_instead`
/// as its mask of blocked signals (a sigsuspend's).
enum class Disposition { kDefault, kIgnored, kCaught, kBlocked };
Disposition disposition(pid_t pid, int sig, const std::uint64_t* blocked_instead = nullptr);

/// The program's clock: a Transport that stamps its device requests (as the preload's runtime
/// does) over the engine connection `base`, and the clock reads and sleeps the supervisor serves.
class TargetClock final : public Transport {
 public:
  TargetClock(Transport& base, const protocol::wire::TimeConfig& config, pid_t pid);

  int call(protocol::wire::Frame& request, protocol::wire::Frame& reply,
           std::chrono::milliseconds timeout, std::string& error) override;

  /// A served call of the program: charges it (the fixed cost, or its CPU time since the last
  /// one) and sends the stop signals that came due.
  void enter();
  /// What clock `kind` reads now.
  [[nodiscard]] std::int64_t reading(ClockKind kind) const {
    return clock_.reading(kind, clock_.now());
  }
  [[nodiscard]] std::int64_t engine_time(ClockKind kind, std::int64_t value) const {
    return clock_.engine_time(kind, value);
  }
  [[nodiscard]] std::int64_t now() const { return clock_.now(); }
  /// A sleep until engine time `deadline`: time moves there, unless a stop signal the program
  /// catches comes first (then false: the sleep is interrupted, EINTR, at that time).
  bool sleep_until(std::int64_t deadline) { return wait(deadline, nullptr); }
  /// A wait for a signal (pause with `blocked` nullptr: the program's own mask; sigsuspend with
  /// its mask): time moves to the run's stop signals, each sent, until one the program would take
  /// (catch, or die of) under that mask (SIGKILL at the latest).
  void wait_for_signal(const std::uint64_t* blocked) { wait(kNever, blocked); }
  /// The run's stop signals sent so far: (signal, engine time).
  [[nodiscard]] const std::vector<std::pair<int, std::int64_t>>& stops() const { return stops_; }
  /// The last engine request at the program's end (the preload's finalize: the World runs to
  /// the program's final time). Returns 0 or an errno.
  int finish(std::string& error);

 private:
  void send_due();
  /// Time moves to `deadline` (true), or to the first stop signal the program takes, with
  /// `blocked` (nullptr: its own mask) as its blocked signals (false).
  bool wait(std::int64_t deadline, const std::uint64_t* blocked);

  Transport& base_;
  VirtualClock clock_;
  pid_t pid_;
  clockid_t cpu_clock_{};
  std::int64_t last_cpu_ = -1;
  std::int64_t pace_real_ns_;  ///< real time at the start, for TimeConfig::pace
  std::vector<std::pair<int, std::int64_t>> stops_;
};

}  // namespace hil::bridge::seccomp
