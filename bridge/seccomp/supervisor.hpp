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
// Everything else runs natively, at native speed: the filter tests the fd number, and only this
// supervisor puts files at 1000 and above. poll/select/epoll on our file behave as on the real
// device (a regular file, like a file without a poll method: always ready; epoll refuses it).
// close is not trapped: a file is known by its name (/proc/PID/fd/N → DIR/hil-i2c-BUS-K).
// Each transfer goes to the engine over the same wire protocol as the preload's.
//
// Wall-clock time only: the vDSO's clock_gettime never reaches a seccomp filter.
#pragma once

#include <linux/filter.h>
#include <sys/types.h>

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "bridge/preload/i2c_session.hpp"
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
  /// SECCOMP_FILTER_FLAG_WAIT_KILLABLE_RECV took (Linux >= 5.19): a call the supervisor has taken
  /// is not interrupted by a handled signal (else it may be made twice, docs/seccomp.md).
  bool killable_wait = false;
  /// What went wrong on the supervisor's side (not the controller's): the run cannot be judged.
  std::string error;
  /// What the controller does that the bridge cannot serve (it cannot read the controller's
  /// memory): the run is INVALID, as for a program the preload cannot reach.
  std::string refused;
};

class Supervisor {
 public:
  /// `endpoint`: the engine (hil serve's or hil run's served engine socket).
  explicit Supervisor(std::string endpoint);
  ~Supervisor();
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  /// In the forked or vforked child, just before its exec: no_new_privs, the filter with a new
  /// listener, the listener sent to the parent over `sock` (a unix socket). System calls only
  /// (safe after vfork). Returns 0 or the errno of what failed.
  [[nodiscard]] int install_in_child(int sock) const;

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

  std::string endpoint_;
  SocketTransport transport_;
  std::unique_ptr<Link> link_;
  std::vector<protocol::wire::BusInfo> buses_;
  std::vector<sock_filter> code_;
  sock_fprog program_{};
  int listener_ = -1;
  int stop_fd_ = -1;
  std::thread thread_;
  /// Every file of ours, by the K of its name memfd:hil-i2c-BUS-K (a dup is the same file).
  std::map<std::uint64_t, std::unique_ptr<I2cSession>> files_;
  std::string files_dir_;  ///< a private folder (mkdtemp) where the files are made
  std::uint64_t next_file_ = 1;
  mutable std::mutex mutex_;  ///< report_
  Report report_;
};

}  // namespace hil::bridge::seccomp
