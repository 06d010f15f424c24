// SPDX-License-Identifier: MIT
// The seccomp bridge: /dev/i2c-N for programs LD_PRELOAD cannot reach (statically linked, raw
// system calls). The controller runs under a seccomp filter whose listed system calls are
// reported to this supervisor (SECCOMP_RET_USER_NOTIF, seccomp_unotify(2)) instead of running:
//   open, openat, openat2             → /dev/i2c-N of an emulated bus, the path resolved as the
//                                        kernel would (cwd, dirfd, ., .., //, symlinks): a file of
//                                        ours (an empty directory, removed, installed at fd >= 1000
//                                        with SECCOMP_IOCTL_NOTIF_ADDFD);
//                                        a bus the rig does not have: ENOENT; anything else runs
//   ioctl with an i2c-dev request      → served on our file with drivers/i2c/i2c-dev.c's semantics
//     (I2C_RETRIES … I2C_PEC, I2C_SMBUS) (the preload's I2cSession; the target's memory through
//                                        process_vm_readv/writev, a bad pointer is EFAULT)
//   read, write, fstat, newfstatat,    → on fd >= 1000: served if it is ours, else run
//   statx, dup, dup2, dup3, fcntl
//   (virtual time) clock reads, sleeps, → the run's clock (target_clock.hpp); threads, processes,
//   exit_group, exec, timers, waits       execs, timers and waits on files: INVALID
// Everything else runs natively, at native speed: the filter tests the fd number, and only this
// supervisor puts files at 1000 and above. poll/select/epoll on our file behave as on the real
// device (a regular file, like a file without a poll method: always ready; epoll refuses it).
// close is not trapped: a file is known by its name (/proc/PID/fd/N → DIR/hil-i2c-BUS-K).
// Each transfer goes to the engine over the same wire protocol as the preload's.
//
// Wall-clock time, or virtual time for a program of one thread (target_clock.hpp): the filter
// then traps the clock reads and sleeps too, and the vDSO (whose clock_gettime never reaches a
// seccomp filter) is hidden from the program at its exec.
#pragma once

#include <linux/filter.h>
#include <linux/seccomp.h>
#include <sys/types.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "bridge/preload/i2c_session.hpp"
#include "bridge/seccomp/target_clock.hpp"
#include "bridge/socket_transport.hpp"

namespace hil::bridge::seccomp {

/// What the supervisor did, for the run's summary.json `bridge` (docs/seccomp.md).
struct Report {
  std::uint64_t notifications = 0;  ///< system calls the filter reported
  std::uint64_t continued = 0;      ///< of them, not ours: run as they were
  std::uint64_t opens = 0;          ///< /dev/i2c-N files installed
  std::uint64_t ioctls = 0, reads = 0, writes = 0, stats = 0, dups = 0;
  std::uint64_t missing_bus = 0;  ///< opens of a /dev/i2c-N the rig does not have (ENOENT)
  std::uint64_t gone = 0;         ///< answers the target was no longer waiting for (a signal)
  /// Virtual time: clock reads and sleeps served, and the run's stop signals sent (signal,
  /// engine time in ns).
  bool virtual_time = false;
  std::uint64_t clock_reads = 0, sleeps = 0;
  std::vector<std::pair<int, std::int64_t>> stop_signals;
  /// What makes the run depend on this host without failing it (a CPU-time clock read).
  std::vector<std::string> notes;
  /// SECCOMP_FILTER_FLAG_WAIT_KILLABLE_RECV took (Linux >= 5.19): a call the supervisor has taken
  /// is not interrupted by a handled signal (else it may be made twice, docs/seccomp.md).
  bool killable_wait = false;
  /// SECCOMP_USER_NOTIF_FD_SYNC_WAKE_UP took (Linux >= 6.6): the supervisor runs on the trapped
  /// call's CPU.
  bool sync_wakeup = false;
  /// What went wrong on the supervisor's side (not the controller's): the run cannot be judged.
  std::string error;
  /// What the controller does that the bridge cannot serve (it cannot read the controller's
  /// memory, or, in virtual time, a wait or a thread it does not serve): the run is INVALID, as
  /// for a program the preload cannot reach.
  std::string refused;
};

/// The filter a Supervisor installs (its execve test matching no call, as after the program's
/// exec), for bench/seccomp_filter_bench.cpp to measure what it costs the calls it lets through.
std::vector<sock_filter> filter_program(bool virtual_time);

class Supervisor {
 public:
  /// `endpoint`: the engine (hil serve's or hil run's served engine socket). `virtual_time`: the
  /// engine keeps virtual time, and the program's clock is served (target_clock.hpp).
  explicit Supervisor(std::string endpoint, bool virtual_time = false);
  ~Supervisor();
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  /// In the forked or vforked child, just before its exec: no_new_privs, the filter with a new
  /// listener, the listener sent to the parent over `sock` (a unix socket). System calls only
  /// (safe after vfork). In virtual time it first asks to be traced (PTRACE_TRACEME), so that
  /// after_exec() can hide the vDSO. Returns 0 or the errno of what failed.
  [[nodiscard]] int install_in_child(int sock) const;
  /// Before the vfork: the arguments of the child's execve of the program, the one exec the
  /// filter lets through in virtual time (a later one is the run's INVALID: its image would read
  /// the clocks through its vDSO).
  void allow_first_exec(const void* path, const void* argv, const void* envp);
  /// In the parent, once the child's exec has succeeded: in virtual time, waits for the exec's
  /// ptrace stop, hides the vDSO (hide_vdso) and detaches. Returns false with `error` set if
  /// that failed (the child is then still stopped: the caller kills it).
  bool after_exec(pid_t pid, std::string& error);

  /// In the parent once the child has exec'd: takes the listener from `sock` and serves it on a
  /// thread of its own, which first connects to the engine (and learns its buses), until every
  /// task under the filter has ended, or stop(). If the engine cannot be reached, the listener is
  /// closed (the program's trapped calls fail with ENOSYS) and report().error says why.
  bool start(int sock, std::string& error);
  /// Stops serving (waits for the thread). Idempotent.
  void stop();
  /// Waits until every task under the filter has ended (the listener hangs up).
  void wait();

  [[nodiscard]] Report report() const;

 private:
  void serve();
  void handle(const void* notification);
  /// Virtual time: serves `n` if it is a clock read, a sleep, or a call virtual time refuses.
  bool serve_time(const seccomp_notif& n, user::Memory& memory, Report& counts,
                  const std::function<void(long)>& answer, const std::function<void()>& run_as_is);

  std::string endpoint_;
  bool virtual_time_;
  pid_t target_ = 0;
  SocketTransport transport_;
  std::unique_ptr<TargetClock> clock_;  ///< virtual time only
  bool finished_ = false;               ///< the engine's last request made (exit_group)
  std::unique_ptr<Link> link_;
  std::vector<protocol::wire::BusInfo> buses_;
  std::vector<sock_filter> code_;
  sock_fprog program_{};
  int listener_ = -1;
  int stop_fd_ = -1;
  std::thread thread_;
  /// Every file of ours, by the K of its name memfd:hil-i2c-BUS-K (a dup is the same file).
  std::map<std::uint64_t, std::unique_ptr<I2cSession>> files_;
  std::string files_dir_;     ///< a private folder (mkdtemp) where the files are made
  int files_dir_lock_ = -1;   ///< files_dir_ open and flock()ed while this supervisor lives
  std::string folder_error_;  ///< why files_dir_ could not be made (start() reports it)
  /// Makes and locks files_dir_ (and removes the folders killed hils left), before the program
  /// starts.
  void make_folder();
  std::uint64_t next_file_ = 1;
  mutable std::mutex mutex_;  ///< report_
  Report report_;
};

}  // namespace hil::bridge::seccomp
