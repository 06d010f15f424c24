// SPDX-License-Identifier: MIT
#include "bridge/seccomp/supervisor.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <linux/audit.h>
#include <linux/futex.h>
#include <linux/i2c-dev.h>
#include <linux/openat2.h>
#include <linux/seccomp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/ptrace.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/sysinfo.h>
#include <sys/time.h>
#include <sys/times.h>
#include <sys/timex.h>
#include <sys/uio.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cctype>
#include <cerrno>
#include <climits>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <deque>
#include <fstream>
#include <iterator>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include "bridge/preload/i2c_dev_stat.hpp"
#include "bridge/preload/i2c_path.hpp"

// Linux 6.6 (Debian 12's headers are 6.1's): the listener's wake-ups run the supervisor on the
// target's CPU, as a synchronous call would (include/uapi/linux/seccomp.h).
#ifndef SECCOMP_IOCTL_NOTIF_SET_FLAGS
#define SECCOMP_IOCTL_NOTIF_SET_FLAGS SECCOMP_IOW(4, __u64)
#endif
#ifndef SECCOMP_USER_NOTIF_FD_SYNC_WAKE_UP
#define SECCOMP_USER_NOTIF_FD_SYNC_WAKE_UP (1UL << 0)
#endif

namespace hil::bridge::seccomp {

namespace {

/// Files of ours are put at this number and above; the filter traps fd-based calls there only.
constexpr unsigned kFirstFd = 1000;
constexpr unsigned kFdLimit = 1U << 20;           ///< (AT_FDCWD and -1 are above: never trapped)
constexpr const char* kFilePrefix = "/hil-i2c-";  ///< a file of ours: DIR/hil-i2c-BUS-K
constexpr std::string_view kFileName = "hil-i2c-";

#if defined(__x86_64__)
constexpr std::uint32_t kArch = AUDIT_ARCH_X86_64;
#elif defined(__aarch64__)
constexpr std::uint32_t kArch = AUDIT_ARCH_AARCH64;
#else
#error "the seccomp bridge knows x86_64 and aarch64"
#endif

/// A BPF program with forward jumps to labels, resolved at the end.
class Assembler {
 public:
  void stmt(std::uint16_t code, std::uint32_t k) { code_.push_back(BPF_STMT(code, k)); }
  /// Jumps to `yes` if the accumulator `op` k holds, else to `no` ("" = the next instruction).
  void jump(std::uint16_t op, std::uint32_t k, const std::string& yes, const std::string& no) {
    fixups_.push_back({code_.size(), yes, no});
    code_.push_back(BPF_JUMP(BPF_JMP | op | BPF_K, k, 0, 0));
  }
  void label(const std::string& name) { labels_[name] = code_.size(); }
  std::vector<sock_filter> finish() {
    for (const auto& f : fixups_) {
      auto offset = [&](const std::string& name) -> std::uint8_t {
        if (name.empty()) return 0;
        const std::size_t to = labels_.at(name);
        if (to <= f.at || to - f.at - 1 > 255) throw std::logic_error("BPF jump out of reach");
        return static_cast<std::uint8_t>(to - f.at - 1);
      };
      code_[f.at].jt = offset(f.yes);
      code_[f.at].jf = offset(f.no);
    }
    return code_;
  }

 private:
  struct Fixup {
    std::size_t at;
    std::string yes, no;
  };
  std::vector<sock_filter> code_;
  std::vector<Fixup> fixups_;
  std::map<std::string, std::size_t> labels_;
};

/// The system calls that read the clocks, wait, or start what one clock cannot serve: trapped in
/// virtual time only (target_clock.hpp).
std::vector<std::uint32_t> time_calls() {
  std::vector<std::uint32_t> v{
      SYS_clock_gettime, SYS_gettimeofday,  SYS_clock_nanosleep, SYS_nanosleep,
      SYS_pselect6,      SYS_ppoll,         SYS_epoll_pwait,     SYS_epoll_pwait2,
      SYS_clone,         SYS_clone3,        SYS_execveat,        SYS_timerfd_create,
      SYS_timer_create,  SYS_setitimer,     SYS_rt_sigtimedwait, SYS_rt_sigsuspend,
      SYS_adjtimex,      SYS_clock_adjtime, SYS_clock_settime,   SYS_settimeofday,
      SYS_times,         SYS_sysinfo};
#ifdef SYS_pause
  v.push_back(SYS_pause);
#endif
#ifdef SYS_time
  v.push_back(SYS_time);
#endif
#ifdef SYS_select
  v.push_back(SYS_select);
#endif
#ifdef SYS_poll
  v.push_back(SYS_poll);
#endif
#ifdef SYS_epoll_wait
  v.push_back(SYS_epoll_wait);
#endif
#ifdef SYS_fork
  v.push_back(SYS_fork);
  v.push_back(SYS_vfork);
#endif
#ifdef SYS_alarm
  v.push_back(SYS_alarm);
#endif
  return v;
}

/// `first_exec`: in virtual time, the (path, argv, envp) pointers of the one execve that starts
/// the program (hil's own, in the memory the vforked child shares): let through; any other
/// execve is trapped (its new image would read the clocks through its vDSO).
std::vector<sock_filter> build_filter(bool virtual_time,
                                      const std::array<std::uint64_t, 3>& first_exec) {
  constexpr std::uint32_t kNr = offsetof(seccomp_data, nr);
  constexpr std::uint32_t kArchOff = offsetof(seccomp_data, arch);
  // The low 32 bits of an argument (little-endian).
  auto arg = [](int i) {
    return static_cast<std::uint32_t>(offsetof(seccomp_data, args) + 8 * static_cast<unsigned>(i));
  };
  Assembler a;
  // Another ABI (i386's int 0x80, x32) is not ours to serve: in wall-clock time it runs (its
  // device calls reach the real machine and fail there); in virtual time its clock reads would
  // not be the run's, so every such call is reported, and the run refused.
  const char* foreign = virtual_time ? "notify" : "allow";
  a.stmt(BPF_LD | BPF_W | BPF_ABS, kArchOff);
  a.jump(BPF_JEQ, kArch, "", foreign);
  a.stmt(BPF_LD | BPF_W | BPF_ABS, kNr);
#if defined(__x86_64__)
  a.jump(BPF_JGE, 0x40000000U, foreign, "");
#endif
  // read and write first: the most frequent calls whose answer depends on their fd (the kernel's
  // cache lets through without the filter only the calls whose answer never depends on their
  // arguments, such as getpid).
  a.jump(BPF_JEQ, SYS_read, "fd", "");
  a.jump(BPF_JEQ, SYS_write, "fd", "");
  std::vector<std::uint32_t> opens{SYS_openat, SYS_openat2};
#ifdef SYS_open
  opens.push_back(SYS_open);
#endif
  for (const std::uint32_t nr : opens) a.jump(BPF_JEQ, nr, "notify", "");
  if (virtual_time) {
    for (const std::uint32_t nr : time_calls()) a.jump(BPF_JEQ, nr, "notify", "");
    a.jump(BPF_JEQ, SYS_futex, "futex", "");
    a.jump(BPF_JEQ, SYS_execve, "execve", "");
    a.jump(BPF_JEQ, SYS_exit_group, "notify", "");  // the engine's last request, then the exit
  }
  a.jump(BPF_JEQ, SYS_ioctl, "ioctl", "");
  std::vector<std::uint32_t> on_fd{SYS_read,    SYS_write,     SYS_newfstatat, SYS_statx,
                                   SYS_dup,     SYS_dup3,      SYS_fcntl,      SYS_readv,
                                   SYS_writev,  SYS_pread64,   SYS_pwrite64,   SYS_preadv,
                                   SYS_pwritev, SYS_preadv2,   SYS_pwritev2,   SYS_lseek,
                                   SYS_fsync,   SYS_fdatasync, SYS_ftruncate};
#ifdef SYS_fstat
  on_fd.push_back(SYS_fstat);
#endif
#ifdef SYS_dup2
  on_fd.push_back(SYS_dup2);
#endif
  for (const std::uint32_t nr : on_fd) a.jump(BPF_JEQ, nr, "fd", "");
  a.stmt(BPF_RET | BPF_K, SECCOMP_RET_ALLOW);  // (BPF jumps go forward only)
  // ioctl: every i2c-dev request, on any fd (a dup2 may have put our file below 1000).
  a.label("ioctl");
  a.stmt(BPF_LD | BPF_W | BPF_ABS, arg(1));
  a.jump(BPF_JEQ, I2C_SMBUS, "notify", "");
  a.jump(BPF_JGE, I2C_RETRIES, "", "allow");
  a.jump(BPF_JGT, I2C_PEC, "allow", "notify");
  // read, write, stat, dup, fcntl: on fd [1000, 2^20) only.
  a.label("fd");
  a.stmt(BPF_LD | BPF_W | BPF_ABS, arg(0));
  a.jump(BPF_JGE, kFirstFd, "", "allow");
  a.jump(BPF_JGE, kFdLimit, "allow", "notify");
  if (virtual_time) {
    // futex: a wait with a timeout only (FUTEX_WAIT, FUTEX_WAIT_BITSET; arg 3 not NULL).
    a.label("futex");
    a.stmt(BPF_LD | BPF_W | BPF_ABS, arg(1));
    a.stmt(BPF_ALU | BPF_AND | BPF_K, FUTEX_CMD_MASK);
    a.jump(BPF_JEQ, FUTEX_WAIT, "futex_timeout", "");
    a.jump(BPF_JEQ, FUTEX_WAIT_BITSET, "futex_timeout", "allow");
    a.label("futex_timeout");
    a.stmt(BPF_LD | BPF_W | BPF_ABS, arg(3));
    a.jump(BPF_JEQ, 0, "", "notify");
    a.stmt(BPF_LD | BPF_W | BPF_ABS, arg(3) + 4);
    a.jump(BPF_JEQ, 0, "allow", "notify");
    a.label("execve");
    for (int i = 0; i < 3; ++i) {
      const auto value = first_exec[static_cast<std::size_t>(i)];
      a.stmt(BPF_LD | BPF_W | BPF_ABS, arg(i));
      a.jump(BPF_JEQ, static_cast<std::uint32_t>(value), "", "notify");
      a.stmt(BPF_LD | BPF_W | BPF_ABS, arg(i) + 4);
      a.jump(BPF_JEQ, static_cast<std::uint32_t>(value >> 32), "", "notify");
    }
    a.stmt(BPF_RET | BPF_K, SECCOMP_RET_ALLOW);
  }
  a.label("allow");
  a.stmt(BPF_RET | BPF_K, SECCOMP_RET_ALLOW);
  a.label("notify");
  a.stmt(BPF_RET | BPF_K, SECCOMP_RET_USER_NOTIF);
  return a.finish();
}

/// The target's memory, through process_vm_readv/writev (or /proc/PID/mem where those are not
/// allowed). A fault is EFAULT for the controller; any other failure is the supervisor's.
class TargetMemory final : public user::Memory {
 public:
  explicit TargetMemory(pid_t pid) : pid_(pid) {}
  ~TargetMemory() override {
    if (mem_ >= 0) ::close(mem_);
  }
  TargetMemory(const TargetMemory&) = delete;
  TargetMemory& operator=(const TargetMemory&) = delete;

  bool read(void* dst, const void* src, std::size_t n) override {
    if (n == 0) return true;
    // One call's structures (i2c_rdwr_ioctl_data, its i2c_msg array, the bytes to write) are
    // usually on one page of the program's stack: the first read takes up to 1 KiB of that page
    // around it, and the next ones come from there (the program waits for this call, so its
    // memory holds still, but for its other threads, whose writes race the kernel's reads too).
    // Never past the page: a page is readable as a whole or not at all.
    const auto at = reinterpret_cast<std::uintptr_t>(src);
    if (at >= window_at_ && n <= window_len_ && at - window_at_ <= window_len_ - n) {
      std::memcpy(dst, window_.data() + (at - window_at_), n);
      return true;
    }
    if (n <= kWindow / 2) {
      const std::uintptr_t page = at & ~std::uintptr_t{4095};
      const std::uintptr_t from = std::max(page, at >= kWindow / 2 ? at - kWindow / 2 : 0);
      const std::uintptr_t to = std::min(page + 4096, from + kWindow);
      if (at + n <= to) {
        iovec local{window_.data(), to - from};
        iovec remote{reinterpret_cast<void*>(from), to - from};
        window_len_ = 0;
        if (::process_vm_readv(pid_, &local, 1, &remote, 1, 0) == static_cast<ssize_t>(to - from)) {
          window_len_ = to - from;
          window_at_ = from;
          std::memcpy(dst, window_.data() + (at - from), n);
          return true;
        }
      }
    }
    iovec local{dst, n};
    iovec remote{const_cast<void*>(src), n};
    const ssize_t got = ::process_vm_readv(pid_, &local, 1, &remote, 1, 0);
    if (got == static_cast<ssize_t>(n)) return true;
    if (got < 0 && (errno == ENOSYS || errno == EPERM)) return via_proc(dst, src, n, false);
    if (got < 0 && errno != EFAULT) failure_ = errno;
    return false;
  }
  bool write(void* dst, const void* src, std::size_t n) override {
    if (n == 0) return true;
    window_len_ = 0;  // (what it held may be what is written now)
    iovec local{const_cast<void*>(src), n};
    iovec remote{dst, n};
    const ssize_t put = ::process_vm_writev(pid_, &local, 1, &remote, 1, 0);
    if (put == static_cast<ssize_t>(n)) return true;
    if (put < 0 && (errno == ENOSYS || errno == EPERM))
      return via_proc(dst, const_cast<void*>(src), n, true);
    if (put < 0 && errno != EFAULT) failure_ = errno;
    return false;
  }
  /// The target's NUL-terminated string at `p` (at most PATH_MAX bytes).
  bool string(std::uint64_t p, std::string& out) {
    out.clear();
    char chunk[256];
    while (out.size() < PATH_MAX) {
      const std::size_t n = std::min<std::size_t>(sizeof chunk, 4096 - (p % 4096));
      if (!read(chunk, reinterpret_cast<const void*>(p), n)) return false;
      if (const void* nul = std::memchr(chunk, 0, n); nul != nullptr) {
        out.append(chunk, static_cast<const char*>(nul) - chunk);
        return true;
      }
      out.append(chunk, n);
      p += n;
    }
    return false;
  }
  /// The errno of a failure that was not the controller's pointer (0 if none).
  [[nodiscard]] int failure() const { return failure_; }

 private:
  bool via_proc(void* a, const void* b, std::size_t n, bool writing) {
    if (mem_ < 0) {
      const std::string path = "/proc/" + std::to_string(pid_) + "/mem";
      mem_ = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
      if (mem_ < 0) {
        failure_ = errno;
        return false;
      }
    }
    const ssize_t r =
        writing ? ::pwrite(mem_, b, n, static_cast<off_t>(reinterpret_cast<std::uintptr_t>(a)))
                : ::pread(mem_, a, n, static_cast<off_t>(reinterpret_cast<std::uintptr_t>(b)));
    return r == static_cast<ssize_t>(n);  // EIO: an address not mapped, the kernel's EFAULT
  }

  static constexpr std::size_t kWindow = 1024;
  pid_t pid_;
  int mem_ = -1;
  int failure_ = 0;
  std::array<std::uint8_t, kWindow> window_{};  ///< the program's memory at window_at_, read once
  std::size_t window_len_ = 0;
  std::uintptr_t window_at_ = 0;
};

/// One byte with room for one fd (SCM_RIGHTS): how the listener goes from child to parent.
struct FdMessage {
  explicit FdMessage(char b) : byte(b) {
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
  }
  FdMessage(const FdMessage&) = delete;
  FdMessage& operator=(const FdMessage&) = delete;
  char byte;
  iovec iov{&byte, 1};
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(int))] = {};
  msghdr msg{};
};

/// times(2)'s CPU times of `pid` (utime, stime, cutime, cstime of /proc/PID/stat, in ticks).
bool cpu_times(pid_t pid, tms& out) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const auto close = text.rfind(')');  // (the command name may hold spaces and parentheses)
  if (close == std::string::npos) return false;
  std::istringstream fields(text.substr(close + 2));
  std::string skip;
  for (int i = 3; i < 14; ++i) fields >> skip;  // state .. cmajflt
  long long u = 0, s = 0, cu = 0, cs = 0;
  if (!(fields >> u >> s >> cu >> cs)) return false;
  out = {static_cast<clock_t>(u), static_cast<clock_t>(s), static_cast<clock_t>(cu),
         static_cast<clock_t>(cs)};
  return true;
}

std::string fd_path(pid_t pid, std::uint64_t fd) {
  return "/proc/" + std::to_string(pid) + "/fd/" + std::to_string(fd);
}

constexpr const char* kDirPrefix = "hil-seccomp-files-";  ///< TMPDIR/hil-seccomp-files-XXXXXX

/// A name mkdtemp gives from kDirPrefix + "XXXXXX".
bool is_folder_name(const char* name) {
  const std::size_t n = std::strlen(kDirPrefix);
  if (std::strncmp(name, kDirPrefix, n) != 0 || std::strlen(name) != n + 6) return false;
  for (const char* c = name + n; *c != '\0'; ++c)
    if (!std::isalnum(static_cast<unsigned char>(*c))) return false;
  return true;
}

bool same_file(const struct stat& a, const struct stat& b) {
  return a.st_dev == b.st_dev && a.st_ino == b.st_ino;
}

/// Removes the folders in `tmp` that supervisors no longer hold: a supervisor keeps its folder
/// flock()ed while it lives, and the kernel drops the lock when its process ends however it ends
/// (kill -9 leaves the folder behind, but not the lock). Only the user's own folders with
/// mkdtemp's names go, over a minute old (a supervisor locks its new folder at once), and only
/// what is empty but for the files of ours a kill interrupted (rmdir; never a symlink, and never
/// an entry that is no longer the folder that was checked).
void remove_stale_dirs(const std::string& tmp) {
  DIR* d = ::opendir(tmp.c_str());
  if (d == nullptr) return;
  const std::time_t now = std::time(nullptr);
  while (const dirent* e = ::readdir(d)) {
    if (!is_folder_name(e->d_name)) continue;
    const int fd = ::openat(::dirfd(d), e->d_name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0) continue;
    struct stat st {};
    if (::fstat(fd, &st) == 0 && st.st_uid == ::geteuid() && now - st.st_mtime > 60 &&
        ::flock(fd, LOCK_EX | LOCK_NB) == 0) {
      if (DIR* inner = ::fdopendir(::dup(fd))) {  // files of ours a kill left half made
        while (const dirent* f = ::readdir(inner))
          if (std::string_view(f->d_name).starts_with(kFileName))
            ::unlinkat(::dirfd(inner), f->d_name, AT_REMOVEDIR);
        ::closedir(inner);
      }
      struct stat now_st {};
      if (::fstatat(::dirfd(d), e->d_name, &now_st, AT_SYMLINK_NOFOLLOW) == 0 &&
          same_file(st, now_st))
        ::unlinkat(::dirfd(d), e->d_name, AT_REMOVEDIR);
    }
    ::close(fd);
  }
  ::closedir(d);
}

/// The lowest fd number >= `from` that the target does not use.
unsigned free_fd(pid_t pid, unsigned from) {
  unsigned fd = std::max(from, kFirstFd);
  while (::access(fd_path(pid, fd).c_str(), F_OK) == 0) ++fd;
  return fd;
}

}  // namespace

std::vector<sock_filter> filter_program(bool virtual_time) {
  return build_filter(virtual_time, {});
}

Supervisor::Supervisor(std::string endpoint, bool virtual_time)
    : endpoint_(std::move(endpoint)),
      virtual_time_(virtual_time),
      transport_(endpoint_),
      code_(build_filter(virtual_time, {})) {
  program_.len = static_cast<unsigned short>(code_.size());
  program_.filter = code_.data();
  make_folder();
}

void Supervisor::make_folder() {
  const char* tmp = std::getenv("TMPDIR");
  const std::string base = tmp != nullptr && *tmp == '/' ? tmp : "/tmp";
  remove_stale_dirs(base);  // left by a hil that was killed
  std::string dir = base + "/" + kDirPrefix + "XXXXXX";
  if (::mkdtemp(dir.data()) == nullptr) {
    folder_error_ =
        "cannot make a folder for the bridge's files: " + dir + ": " + std::strerror(errno);
    return;
  }
  // Its files are known by the name the kernel gives them (/proc/PID/fd/N): the folder's own,
  // without the symlinks, "//" or trailing "/" TMPDIR may have.
  errno = 0;
  char* real = ::realpath(dir.c_str(), nullptr);
  const bool resolved = real != nullptr;
  files_dir_ = resolved ? real : dir;
  std::free(real);
  files_dir_lock_ = ::open(files_dir_.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  struct stat held {};
  struct stat named {};
  if (!resolved || files_dir_lock_ < 0 || ::flock(files_dir_lock_, LOCK_EX) != 0 ||
      ::fstat(files_dir_lock_, &held) != 0 || ::stat(files_dir_.c_str(), &named) != 0 ||
      !same_file(held, named))
    folder_error_ = "cannot hold the folder for the bridge's files: " + files_dir_ + ": " +
                    (errno != 0 ? std::strerror(errno) : "it was replaced");
}

Supervisor::~Supervisor() { stop(); }

int Supervisor::install_in_child(int sock) const {
  // Virtual time: stopped after the exec, for after_exec() to hide the vDSO.
  if (virtual_time_ && ::ptrace(PTRACE_TRACEME, 0, nullptr, nullptr) != 0) return errno;
#if defined(__x86_64__)
  // rdtsc reads time no filter sees: in virtual time it faults (SIGSEGV) instead of answering.
  if (virtual_time_) ::prctl(PR_SET_TSC, PR_TSC_SIGSEGV, 0, 0, 0);
#endif
  if (::prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0) return errno;
  // WAIT_KILLABLE_RECV (Linux 5.19): once received, a call is not interrupted by a signal the
  // program handles, so a transfer is never made twice (the call restarted after its answer).
  long listener = ::syscall(
      SYS_seccomp, SECCOMP_SET_MODE_FILTER,
      SECCOMP_FILTER_FLAG_NEW_LISTENER | SECCOMP_FILTER_FLAG_WAIT_KILLABLE_RECV, &program_);
  char byte = 'K';  // (the parent learns whether the killable wait took)
  if (listener < 0 && errno == EINVAL) {
    listener = ::syscall(SYS_seccomp, SECCOMP_SET_MODE_FILTER, SECCOMP_FILTER_FLAG_NEW_LISTENER,
                         &program_);
    byte = 'I';
  }
  if (listener < 0) return errno;
  const int fd = static_cast<int>(listener);
  FdMessage m(byte);
  cmsghdr* c = CMSG_FIRSTHDR(&m.msg);
  c->cmsg_level = SOL_SOCKET;
  c->cmsg_type = SCM_RIGHTS;
  c->cmsg_len = CMSG_LEN(sizeof(int));
  std::memcpy(CMSG_DATA(c), &fd, sizeof fd);
  const int rc = ::sendmsg(sock, &m.msg, MSG_NOSIGNAL) == 1 ? 0 : errno;
  ::close(fd);
  return rc;
}

bool Supervisor::start(int sock, std::string& error) {
  FdMessage m(0);
  if (::recvmsg(sock, &m.msg, MSG_CMSG_CLOEXEC) != 1) {
    error =
        std::string("the controller's seccomp listener did not arrive: ") + std::strerror(errno);
    return false;
  }
  const cmsghdr* c = CMSG_FIRSTHDR(&m.msg);
  if (c == nullptr || c->cmsg_type != SCM_RIGHTS) {
    error = "the controller's seccomp listener did not arrive";
    return false;
  }
  std::memcpy(&listener_, CMSG_DATA(c), sizeof listener_);
  if (!folder_error_.empty()) {
    error = folder_error_;
    return false;
  }
  report_.killable_wait = m.byte == 'K';
  // Where the kernel has it, a trapped call and its answer hand the CPU over directly (the
  // target waits for us in any case); elsewhere the wake-ups are ordinary ones.
  report_.sync_wakeup =
      ::ioctl(listener_, SECCOMP_IOCTL_NOTIF_SET_FLAGS, SECCOMP_USER_NOTIF_FD_SYNC_WAKE_UP) == 0;
  stop_fd_ = ::eventfd(0, EFD_CLOEXEC);
  if (stop_fd_ < 0) {
    error = std::string("eventfd: ") + std::strerror(errno);
    return false;
  }
  thread_ = std::thread([this] { serve(); });
  return true;
}

void Supervisor::allow_first_exec(const void* path, const void* argv, const void* envp) {
  code_ = build_filter(virtual_time_, {reinterpret_cast<std::uintptr_t>(path),
                                       reinterpret_cast<std::uintptr_t>(argv),
                                       reinterpret_cast<std::uintptr_t>(envp)});
  program_.len = static_cast<unsigned short>(code_.size());
  program_.filter = code_.data();
}

bool Supervisor::after_exec(pid_t pid, std::string& error) {
  target_ = pid;
  if (!virtual_time_) return true;
  int status = 0;
  pid_t got = -1;
  do {
    got = ::waitpid(pid, &status, __WALL);
  } while (got < 0 && errno == EINTR);
  if (got == pid && WIFEXITED(status)) {
    error = "the program did not start (its exec failed: status " +
            std::to_string(WEXITSTATUS(status)) + ")";
    return false;
  }
  if (got != pid || !WIFSTOPPED(status) || WSTOPSIG(status) != SIGTRAP) {
    error = "the program did not stop at its exec for the seccomp bridge's virtual time (ptrace)";
    return false;
  }
  if (hide_vdso(pid, error) != 0) {
    error = "cannot hide the vDSO from the program (virtual time): " + error;
    return false;
  }
  if (::ptrace(PTRACE_DETACH, pid, nullptr, nullptr) != 0) {
    error = std::string("PTRACE_DETACH: ") + std::strerror(errno);
    return false;
  }
  return true;
}

void Supervisor::wait() {
  if (thread_.joinable()) thread_.join();
}

void Supervisor::stop() {
  if (thread_.joinable()) {
    const std::uint64_t one = 1;
    if (::write(stop_fd_, &one, sizeof one) < 0) {
    }
    thread_.join();
  }
  for (int* fd : {&listener_, &stop_fd_}) {
    if (*fd >= 0) ::close(*fd);
    *fd = -1;
  }
  if (!files_dir_.empty()) ::rmdir(files_dir_.c_str());
  files_dir_.clear();
  if (files_dir_lock_ >= 0) ::close(files_dir_lock_);
  files_dir_lock_ = -1;
}

Report Supervisor::report() const {
  const std::lock_guard lock(mutex_);
  return report_;
}

void Supervisor::serve() {
  {
    std::string error;
    if (transport_.connect(error, std::chrono::seconds(10)) != 0) {
      ::close(listener_);
      listener_ = -1;
      const std::lock_guard lock(mutex_);
      report_.error = "cannot reach the engine at " + endpoint_ + ": " + error;
      return;
    }
  }
  buses_ = transport_.hello()->buses;
  {
    const auto& time = transport_.hello()->time;
    const bool engine_virtual = time.mode == protocol::wire::TimeConfig::kVirtual;
    if (engine_virtual != virtual_time_) {
      ::close(listener_);
      listener_ = -1;
      const std::lock_guard lock(mutex_);
      report_.error = std::string("the engine at ") + endpoint_ + " keeps " +
                      (engine_virtual ? "virtual" : "wall-clock") +
                      " time, the seccomp bridge was started for the other";
      return;
    }
    if (virtual_time_) clock_ = std::make_unique<TargetClock>(transport_, time, target_);
  }
  link_ = clock_ ? std::make_unique<Link>(*clock_) : std::make_unique<Link>(transport_);
  {
    const std::lock_guard lock(mutex_);
    report_.virtual_time = virtual_time_;
  }
  seccomp_notif_sizes sizes{};
  if (::syscall(SYS_seccomp, SECCOMP_GET_NOTIF_SIZES, 0, &sizes) != 0) {
    const std::lock_guard lock(mutex_);
    report_.error = std::string("SECCOMP_GET_NOTIF_SIZES: ") + std::strerror(errno);
    return;
  }
  std::vector<std::uint8_t> notification(
      std::max<std::size_t>(sizes.seccomp_notif, sizeof(seccomp_notif)));
  for (;;) {
    pollfd p[2] = {{listener_, POLLIN, 0}, {stop_fd_, POLLIN, 0}};
    if (::poll(p, 2, -1) < 0) {
      if (errno == EINTR) continue;
      const std::lock_guard lock(mutex_);
      report_.error = std::string("poll on the seccomp listener: ") + std::strerror(errno);
      return;
    }
    if (p[1].revents != 0) return;
    if ((p[0].revents & POLLIN) != 0) {
      std::fill(notification.begin(), notification.end(), 0);
      if (::ioctl(listener_, SECCOMP_IOCTL_NOTIF_RECV, notification.data()) != 0) {
        // ENOENT: the caller was interrupted before we took it (or, spuriously, after a freeze).
        if (errno == EINTR || errno == ENOENT) continue;
        const std::lock_guard lock(mutex_);
        report_.error = std::string("SECCOMP_IOCTL_NOTIF_RECV: ") + std::strerror(errno);
        return;
      }
      handle(notification.data());
      continue;
    }
    if ((p[0].revents & (POLLHUP | POLLERR)) != 0) {  // every task under the filter ended
      // A program killed by a signal made no exit_group: its last request now, if the engine
      // still serves (hil run may have ended the run already, as for a preload's such program).
      if (std::string error; clock_ && !finished_) clock_->finish(error);
      return;
    }
  }
}

bool Supervisor::serve_time(const seccomp_notif& n, user::Memory& memory, Report& counts,
                            const std::function<void(long)>& answer,
                            const std::function<void()>& run_as_is) {
  const auto nr = static_cast<long>(n.data.nr);
  const auto& args = n.data.args;
  TargetClock& clock = *clock_;
  auto put = [&](std::uint64_t at, const auto& value) {
    return memory.write(reinterpret_cast<void*>(at), &value, sizeof value);
  };
  // A sleep of the program to engine time `deadline`: 0, or EINTR (a stop signal it catches)
  // with the time left written to `rem` (0: none).
  auto sleep = [&](std::int64_t deadline, std::uint64_t rem) {
    counts.sleeps = 1;
    if (clock.sleep_until(deadline)) return answer(0);
    if (rem != 0 && !put(rem, to_timespec(std::max<std::int64_t>(0, deadline - clock.now()))))
      return answer(-EFAULT);
    answer(-EINTR);
  };
  // What virtual time does not cover here: it runs, and the run is INVALID (never a verdict
  // on a clock that was not the run's).
  auto refuse = [&](const std::string& what) {
    counts.refused = "under the seccomp bridge in virtual time, the program " + what +
                     ", which virtual time does not serve for a program LD_PRELOAD cannot reach "
                     "(docs/seccomp.md); run it with --time wall";
    run_as_is();
  };
  auto read_timespec = [&](std::uint64_t at, timespec& t) {
    return memory.read(&t, reinterpret_cast<const void*>(at), sizeof t);
  };
  // A wait for a signal with `mask` blocked: the next one is the run's stop. It is sent (then
  // pending), and the real call runs and takes it under its own mask.
  auto wait_for_signal = [&](const std::uint64_t* mask) {  // (nullptr: the program's own)
    clock.enter();
    counts.sleeps = 1;
    clock.wait_for_signal(mask);
    run_as_is();
  };
  if (static_cast<pid_t>(n.pid) != target_) {
    // A thread or process it started (refused when it began): its calls run as they are, off
    // the run's clock.
    if (nr == SYS_exit_group)
      run_as_is();
    else
      refuse("makes a clock or wait call from a second thread or process");
    return true;
  }
  if (nr == SYS_clock_gettime) {
    const ClockKind kind = classify(static_cast<clockid_t>(args[0]));
    if (kind == ClockKind::kReal) {
      // A CPU-time clock stays real (as under the preload), and the report says so.
      counts.notes.emplace_back(
          "virtual time: the program reads a CPU-time clock, which stays real: what it does with "
          "it depends on this host");
      run_as_is();
    } else {
      clock.enter();
      counts.clock_reads = 1;
      answer(put(args[1], to_timespec(clock.reading(kind))) ? 0 : -EFAULT);
    }
  } else if (nr == SYS_gettimeofday) {
    clock.enter();
    counts.clock_reads = 1;
    const std::int64_t ns = clock.reading(ClockKind::kRealtime);
    const timeval tv{static_cast<time_t>(ns / 1'000'000'000),
                     static_cast<suseconds_t>((ns % 1'000'000'000) / 1000)};
    const struct timezone tz {};  // UTC, no DST
    const bool ok = (args[0] == 0 || put(args[0], tv)) && (args[1] == 0 || put(args[1], tz));
    answer(ok ? 0 : -EFAULT);
#ifdef SYS_time
  } else if (nr == SYS_time) {
    clock.enter();
    counts.clock_reads = 1;
    const auto t = static_cast<time_t>(clock.reading(ClockKind::kRealtime) / 1'000'000'000);
    answer(args[0] == 0 || put(args[0], t) ? t : -EFAULT);
#endif
  } else if (nr == SYS_clock_nanosleep || nr == SYS_nanosleep) {
    const bool plain = nr == SYS_nanosleep;
    const ClockKind kind =
        plain ? ClockKind::kMonotonic : classify(static_cast<clockid_t>(args[0]));
    const bool absolute = !plain && (args[1] & TIMER_ABSTIME) != 0;
    timespec req{};
    const auto id = static_cast<clockid_t>(args[0]);
    const bool cpu_clock =
        id == CLOCK_PROCESS_CPUTIME_ID || id == CLOCK_THREAD_CPUTIME_ID || id < 0;
    if (kind == ClockKind::kReal && cpu_clock) {
      refuse("sleeps on a CPU-time clock (clock_nanosleep)");
    } else if (kind == ClockKind::kReal) {
      run_as_is();  // not a clock (the kernel says EINVAL)
    } else if (!read_timespec(plain ? args[0] : args[2], req)) {
      answer(-EFAULT);
    } else if (!valid_interval(req)) {
      answer(-EINVAL);
    } else {
      clock.enter();
      const std::int64_t deadline =
          absolute ? clock.engine_time(kind, to_ns(req)) : clock.now() + to_ns(req);
      sleep(deadline, absolute ? 0 : (plain ? args[1] : args[3]));
    }
  } else if (
#ifdef SYS_select
      nr == SYS_select ||
#endif
      nr == SYS_pselect6) {
    // select(0, NULL, NULL, NULL, &t) is a sleep; a wait on files with a timeout is not served.
    const bool is_pselect = nr == SYS_pselect6;
    const bool no_files =
        static_cast<int>(args[0]) == 0 || (args[1] == 0 && args[2] == 0 && args[3] == 0);
    timespec t{};
    bool have = args[4] != 0;
    if (have && !is_pselect) {
      timeval tv{};
      have = memory.read(&tv, reinterpret_cast<const void*>(args[4]), sizeof tv);
      t = {tv.tv_sec, tv.tv_usec * 1000};
      if (have && (tv.tv_usec < 0 || tv.tv_usec >= 1'000'000)) t.tv_nsec = -1;
    } else if (have) {
      have = read_timespec(args[4], t);
    }
    if (args[4] != 0 && !have) {
      answer(-EFAULT);
    } else if (have && t.tv_sec == 0 && t.tv_nsec == 0) {
      run_as_is();  // a poll of the files: no time passes
    } else if (no_files && !have) {
      wait_for_signal(nullptr);  // select(0, NULL, NULL, NULL, NULL): pause()
    } else if (no_files) {
      if (!valid_interval(t)) {
        answer(-EINVAL);
      } else {
        clock.enter();
        const std::int64_t deadline = clock.now() + to_ns(t);
        counts.sleeps = 1;
        if (clock.sleep_until(deadline)) {
          // select and pselect6 write back the time left
          const bool ok = is_pselect ? put(args[4], timespec{}) : put(args[4], timeval{});
          answer(ok ? 0 : -EFAULT);
        } else {
          answer(-EINTR);
        }
      }
    } else {
      refuse(have ? "waits on files with a timeout (select)" : "waits on files for ever (select)");
    }
  } else if (
#ifdef SYS_poll
      nr == SYS_poll ||
#endif
      nr == SYS_ppoll) {
    std::int64_t ns = -1;  // for ever
    bool ok = true;
    if (nr == SYS_ppoll) {
      timespec t{};
      if (args[2] != 0) {
        ok = read_timespec(args[2], t);
        ns = ok && valid_interval(t) ? to_ns(t) : -2;
      }
    } else {
      ns = static_cast<int>(args[2]) < 0 ? -1 : std::int64_t{static_cast<int>(args[2])} * 1'000'000;
    }
    if (!ok) {
      answer(-EFAULT);
    } else if (ns == -2) {
      answer(-EINVAL);
    } else if (ns == 0) {
      run_as_is();
    } else if (args[1] == 0 && ns < 0) {
      wait_for_signal(nullptr);  // poll(NULL, 0, -1): pause()
    } else if (args[1] == 0 && ns > 0) {
      clock.enter();
      counts.sleeps = 1;
      answer(clock.sleep_until(clock.now() + ns) ? 0 : -EINTR);
    } else {
      refuse(ns > 0 ? "waits on files with a timeout (poll)" : "waits on files for ever (poll)");
    }
  } else if (
#ifdef SYS_epoll_wait
      nr == SYS_epoll_wait ||
#endif
      nr == SYS_epoll_pwait || nr == SYS_epoll_pwait2) {
    bool zero = false;
    if (nr == SYS_epoll_pwait2) {
      timespec t{};
      zero = args[3] != 0 && read_timespec(args[3], t) && t.tv_sec == 0 && t.tv_nsec == 0;
    } else {
      zero = static_cast<int>(args[3]) == 0;
    }
    if (zero)
      run_as_is();
    else
      refuse("waits on files with epoll");
  } else if (nr == SYS_clone || nr == SYS_clone3
#ifdef SYS_fork
             || nr == SYS_fork || nr == SYS_vfork
#endif
  ) {
    refuse("starts a thread or a process (one clock serves one thread)");
  } else if (nr == SYS_exit_group) {
    // The preload's finalize: the World runs to the program's final time before it exits.
    if (!finished_ && static_cast<pid_t>(n.pid) == target_) {  // (not a child it left behind)
      finished_ = true;
      if (std::string error; clock.finish(error) != 0)
        counts.error = "the engine's last request at the program's exit: " + error;
    }
    run_as_is();
  } else if (nr == SYS_futex) {
    // (only a wait with a timeout reaches here) One thread: nothing else can wake it, so it is a
    // sleep to its timeout, unless the word has changed (EAGAIN).
    const auto op = static_cast<int>(args[1]);
    std::uint32_t word = 0;
    timespec t{};
    if (!memory.read(&word, reinterpret_cast<const void*>(args[0]), sizeof word) ||
        !read_timespec(args[3], t)) {
      answer(-EFAULT);
    } else if (word != static_cast<std::uint32_t>(args[2])) {
      answer(-EAGAIN);
    } else if (!valid_interval(t)) {
      answer(-EINVAL);
    } else {
      clock.enter();
      const bool absolute = (op & FUTEX_CMD_MASK) == FUTEX_WAIT_BITSET;
      const ClockKind kind =
          (op & FUTEX_CLOCK_REALTIME) != 0 ? ClockKind::kRealtime : ClockKind::kMonotonic;
      const std::int64_t deadline =
          absolute ? clock.engine_time(kind, to_ns(t)) : clock.now() + to_ns(t);
      counts.sleeps = 1;
      answer(clock.sleep_until(deadline) ? -ETIMEDOUT : -EINTR);
    }
  } else if (nr == SYS_rt_sigsuspend
#ifdef SYS_pause
             || nr == SYS_pause
#endif
  ) {
    std::uint64_t mask = 0;
    if (nr != SYS_rt_sigsuspend)
      wait_for_signal(nullptr);  // pause: the program's own mask
    else if (!memory.read(&mask, reinterpret_cast<const void*>(args[0]), sizeof mask))
      answer(-EFAULT);
    else
      wait_for_signal(&mask);
  } else if (nr == SYS_rt_sigtimedwait) {
    refuse("waits for signals (sigwaitinfo, sigtimedwait)");
  } else if (nr == SYS_adjtimex || nr == SYS_clock_adjtime) {
    // Reading the kernel's clock state (ntp_gettime): served, with the run's time in it.
    // Changing it: refused, and not made.
    const bool by_id = nr == SYS_clock_adjtime;
    const std::uint64_t at = by_id ? args[1] : args[0];
    timex tx{};
    if (by_id && static_cast<clockid_t>(args[0]) != CLOCK_REALTIME) {
      refuse("reads or adjusts a clock other than CLOCK_REALTIME (clock_adjtime)");
    } else if (!memory.read(&tx, reinterpret_cast<const void*>(at), sizeof tx)) {
      answer(-EFAULT);
    } else if (tx.modes != 0) {
      counts.refused =
          "under the seccomp bridge in virtual time, the program adjusts the clock "
          "(adjtimex); it was answered EPERM; run it with --time wall";
      answer(-EPERM);
    } else {
      timex now{};
      const int state = ::adjtimex(&now);
      clock.enter();
      counts.clock_reads = 1;
      const std::int64_t ns = clock.reading(ClockKind::kRealtime);
      now.time.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
      now.time.tv_usec = static_cast<suseconds_t>(
          (now.status & STA_NANO) != 0 ? ns % 1'000'000'000 : (ns % 1'000'000'000) / 1000);
      answer(state < 0 ? -errno : (put(at, now) ? state : -EFAULT));
    }
  } else if (nr == SYS_clock_settime || nr == SYS_settimeofday) {
    counts.refused =
        "under the seccomp bridge in virtual time, the program sets the clock; it "
        "was answered EPERM; run it with --time wall";
    answer(-EPERM);
  } else if (nr == SYS_times) {
    // Its value is the ticks since boot (the run's monotonic clock); the CPU times stay real.
    clock.enter();
    counts.clock_reads = 1;
    const long hz = ::sysconf(_SC_CLK_TCK);
    const auto ticks =
        static_cast<clock_t>(clock.reading(ClockKind::kMonotonic) / (1'000'000'000 / hz));
    tms t{};
    if (args[0] == 0 || (cpu_times(target_, t) && put(args[0], t)))
      answer(ticks);
    else
      answer(-EFAULT);
  } else if (nr == SYS_sysinfo) {
    struct sysinfo si {};
    if (::sysinfo(&si) != 0) {
      answer(-errno);
    } else {
      clock.enter();
      counts.clock_reads = 1;
      si.uptime = static_cast<long>(clock.reading(ClockKind::kMonotonic) / 1'000'000'000);
      answer(put(args[0], si) ? 0 : -EFAULT);
    }
  } else if (nr == SYS_execve || nr == SYS_execveat) {  // (not the one that started it)
    refuse("execs a new program (which would read the clocks through its vDSO)");
  } else if (nr == SYS_timerfd_create || nr == SYS_timer_create || nr == SYS_setitimer
#ifdef SYS_alarm
             || nr == SYS_alarm
#endif
  ) {
    refuse("arms a timer");
  } else {
    return false;
  }
  return true;
}

void Supervisor::handle(const void* raw) {
  const auto& n = *static_cast<const seccomp_notif*>(raw);
  const pid_t pid = static_cast<pid_t>(n.pid);
  const auto& args = n.data.args;
  TargetMemory memory(pid);
  Report counts;  // what this call adds
  counts.notifications = 1;

  auto answer = [&](long rc) {
    seccomp_notif_resp r{};
    r.id = n.id;
    if (rc < 0)
      r.error = static_cast<std::int32_t>(rc);
    else
      r.val = rc;
    if (::ioctl(listener_, SECCOMP_IOCTL_NOTIF_SEND, &r) != 0) counts.gone = 1;
  };
  auto run_as_is = [&] {
    seccomp_notif_resp r{};
    r.id = n.id;
    r.flags = SECCOMP_USER_NOTIF_FLAG_CONTINUE;
    if (::ioctl(listener_, SECCOMP_IOCTL_NOTIF_SEND, &r) != 0) counts.gone = 1;
    counts.continued = 1;
  };
  // Puts `src` (a file of this process) in the target at `target_fd` and answers with it.
  auto install = [&](int src, unsigned target_fd, bool cloexec) {
    seccomp_notif_addfd add{};
    add.id = n.id;
    add.flags = SECCOMP_ADDFD_FLAG_SETFD | SECCOMP_ADDFD_FLAG_SEND;
    add.srcfd = static_cast<std::uint32_t>(src);
    add.newfd = target_fd;
    add.newfd_flags = cloexec ? O_CLOEXEC : 0;
    if (::ioctl(listener_, SECCOMP_IOCTL_NOTIF_ADDFD, &add) < 0) {
      if (errno == ENOENT)
        counts.gone = 1;
      else
        answer(errno == EBADF ? -EMFILE : -errno);  // past the target's RLIMIT_NOFILE
    }
  };
  // Our file at `fd` in the target: its session, or nullptr (not ours: it runs as it is).
  auto session_of = [&](std::uint64_t fd) -> I2cSession* {
    char link[PATH_MAX];  // (the folder is under $TMPDIR, which may be long)
    const ssize_t len = ::readlink(fd_path(pid, fd).c_str(), link, sizeof link - 1);
    if (len <= 0) return nullptr;
    link[len] = '\0';
    const std::string target(link);
    if (!target.starts_with(files_dir_ + kFilePrefix)) return nullptr;
    const auto dash = target.find('-', files_dir_.size() + std::strlen(kFilePrefix));
    if (dash == std::string::npos) return nullptr;
    const auto it = files_.find(std::strtoull(target.c_str() + dash + 1, nullptr, 10));
    return it == files_.end() ? nullptr : it->second.get();
  };
  // A new fd for the file at `old_fd` (a dup: the same file, so the same i2c-dev state).
  auto duplicate = [&](std::uint64_t old_fd, unsigned target_fd, bool cloexec) {
    const int src = ::open(fd_path(pid, old_fd).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (src < 0) {
      answer(-EBADF);
      return;
    }
    install(src, target_fd, cloexec);
    ::close(src);
    counts.dups = 1;
  };

  const auto nr = static_cast<long>(n.data.nr);
  bool is_open = nr == SYS_openat || nr == SYS_openat2;
#ifdef SYS_open
  is_open = is_open || nr == SYS_open;
#endif
  bool foreign = n.data.arch != kArch;
#if defined(__x86_64__)
  foreign = foreign || nr >= 0x40000000;
#endif
  if (foreign) {
    // (virtual time only: the filter lets them run in wall-clock time)
    counts.refused =
        "under the seccomp bridge in virtual time, the program made a system call of another ABI "
        "(i386's int 0x80, or x32), whose clock reads and waits are not the run's; run it with "
        "--time wall";
    run_as_is();
  } else if (is_open) {
#ifdef SYS_open
    const bool plain = nr == SYS_open;
#else
    const bool plain = false;
#endif
    const std::uint64_t path_at = plain ? args[0] : args[1];
    std::uint64_t flags = plain ? args[1] : args[2];
    std::string path, resolved;
    bool trailing_slash = false;
    const bool read = memory.string(path_at, path);
    if (read) {
      // Where the path is relative to: the cwd, or the dirfd's directory.
      const auto dirfd = static_cast<int>(args[0]);
      std::string base = "/";
      char link[PATH_MAX];
      const std::string at = plain || dirfd == AT_FDCWD
                                 ? "/proc/" + std::to_string(pid) + "/cwd"
                                 : fd_path(pid, static_cast<std::uint64_t>(dirfd) & 0xFFFFFFFFU);
      if (const ssize_t len = ::readlink(at.c_str(), link, sizeof link - 1); len > 0)
        base.assign(link, static_cast<std::size_t>(len));
      resolved = resolve_path("/proc/" + std::to_string(pid) + "/root", base, path, trailing_slash)
                     .value_or(path);
    }
    if (!read && memory.failure() != 0) {
      answer(-EIO);  // fail closed: never let a call through unread
    } else if (!read) {
      run_as_is();  // the kernel reports the bad pointer (EFAULT) itself
    } else if (const auto bus = i2c_bus_of(resolved); !bus) {
      run_as_is();
    } else if (trailing_slash) {
      answer(-ENOTDIR);  // a device is not a directory
    } else if (nr == SYS_openat2 &&
               !memory.read(&flags, reinterpret_cast<const void*>(args[2]), sizeof flags)) {
      answer(-EFAULT);
    } else if (::ioctl(listener_, SECCOMP_IOCTL_NOTIF_ID_VALID, &n.id) != 0) {
      counts.gone = 1;  // read from a caller that is no longer waiting
    } else {
      const protocol::wire::BusInfo* info = nullptr;
      for (const auto& b : buses_)
        if (b.number == *bus) info = &b;
      const int f = static_cast<int>(flags);
      if (info == nullptr) {
        // As the preload does: a bus the rig does not have does not exist, even if the machine
        // has a real one.
        const std::string line = "hil-bridge: " + path +
                                 (resolved != path ? " (" + resolved + ")" : std::string()) +
                                 " is not a bus of this scenario (the seccomp bridge serves " +
                                 std::to_string(buses_.size()) + " bus(es))\n";
        if (::write(STDERR_FILENO, line.data(), line.size()) < 0) {
        }
        counts.missing_bus = 1;
        answer(-ENOENT);
      } else if ((f & O_CREAT) != 0 && (f & O_EXCL) != 0) {
        answer(-EEXIST);
      } else if ((f & O_DIRECTORY) != 0) {
        answer(-ENOTDIR);
      } else {
        // The file the target holds is an empty directory of ours, removed at once: what the
        // filter does not trap fails loudly on it (read: EISDIR, write: EBADF), never succeeds
        // in silence; its name says which file of ours it is.
        const std::uint64_t k = next_file_++;
        const std::string dir =
            files_dir_ + kFilePrefix + std::to_string(*bus) + "-" + std::to_string(k);
        const int held = ::mkdir(dir.c_str(), 0500) == 0
                             ? ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC)
                             : -1;
        const int e = errno;
        ::rmdir(dir.c_str());
        if (held < 0 && e == ENOENT) {
          // Our folder is gone (something removed it while the run went on): this run cannot
          // be served as asked, and must not pass.
          counts.error = "the bridge's folder " + files_dir_ +
                         " was removed while the run went on: a device open failed (EIO)";
          answer(-EIO);
        } else if (held < 0) {
          answer(-ENFILE);
        } else {
          files_[k] = std::make_unique<I2cSession>(*link_, info->number, info->profile);
          install(held, free_fd(pid, kFirstFd), (f & O_CLOEXEC) != 0);
          ::close(held);
          counts.opens = 1;
        }
      }
    }
  } else if (nr == SYS_ioctl) {
    if (I2cSession* s = session_of(args[0])) {
      answer(s->ioctl(static_cast<unsigned long>(args[1] & 0xFFFFFFFFU),
                      static_cast<unsigned long>(args[2]), memory));
      counts.ioctls = 1;
    } else {
      run_as_is();
    }
  } else if (nr == SYS_read || nr == SYS_write) {
    if (I2cSession* s = session_of(args[0])) {
      void* buf = reinterpret_cast<void*>(args[1]);
      const auto count = static_cast<std::size_t>(args[2]);
      answer(nr == SYS_read ? s->read(buf, count, memory) : s->write(buf, count, memory));
      (nr == SYS_read ? counts.reads : counts.writes) = 1;
    } else {
      run_as_is();
    }
  } else if (nr == SYS_readv || nr == SYS_writev) {
    // i2c-dev has read and write but no read_iter: the kernel makes one read or write per iovec
    // and stops at the first that fails or comes back short.
    if (I2cSession* s = session_of(args[0])) {
      const auto n_iov = static_cast<std::size_t>(args[2]);
      if (n_iov > 1024) {
        answer(-EINVAL);
      } else {
        std::vector<iovec> iov(n_iov);
        if (!memory.read(iov.data(), reinterpret_cast<const void*>(args[1]),
                         iov.size() * sizeof(iovec))) {
          answer(-EFAULT);
        } else {
          long total = 0;
          long rc = 0;
          for (const iovec& v : iov) {
            if (v.iov_len == 0) continue;
            rc = nr == SYS_readv ? s->read(v.iov_base, v.iov_len, memory)
                                 : s->write(v.iov_base, v.iov_len, memory);
            if (rc < 0) break;
            total += rc;
            if (static_cast<std::size_t>(rc) < v.iov_len) break;
          }
          answer(total > 0 || rc >= 0 ? total : rc);
          (nr == SYS_readv ? counts.reads : counts.writes) = 1;
        }
      }
    } else {
      run_as_is();
    }
  } else if (nr == SYS_pread64 || nr == SYS_pwrite64 || nr == SYS_preadv || nr == SYS_pwritev ||
             nr == SYS_preadv2 || nr == SYS_pwritev2 || nr == SYS_lseek) {
    // Not seekable (no_llseek), as the preload answers.
    if (session_of(args[0]) != nullptr)
      answer(-ESPIPE);
    else
      run_as_is();
  } else if (nr == SYS_fsync || nr == SYS_fdatasync || nr == SYS_ftruncate) {
    if (session_of(args[0]) != nullptr)
      answer(-EINVAL);  // a character device: no fsync, not a regular file
    else
      run_as_is();
  } else if (nr == SYS_newfstatat || nr == SYS_statx
#ifdef SYS_fstat
             || nr == SYS_fstat
#endif
  ) {
    I2cSession* s = session_of(args[0]);
    bool by_fd = false;
#ifdef SYS_fstat
    by_fd = nr == SYS_fstat;
#endif
    if (s != nullptr && !by_fd) {
      // Only the fd itself (an empty path with AT_EMPTY_PATH) is this file.
      std::string path;
      const std::uint64_t at_flags = nr == SYS_statx ? args[2] : args[3];
      if ((at_flags & AT_EMPTY_PATH) == 0 || !memory.string(args[1], path) || !path.empty())
        s = nullptr;
    }
    if (s == nullptr) {
      run_as_is();
    } else if (nr == SYS_statx) {
      struct statx st {};
      fill_i2c_statx(&st, s->bus());
      answer(memory.write(reinterpret_cast<void*>(args[4]), &st, sizeof st) ? 0 : -EFAULT);
      counts.stats = 1;
    } else {
      struct stat st {};
      fill_i2c_stat(&st, s->bus());
      const std::uint64_t out = by_fd ? args[1] : args[2];
      answer(memory.write(reinterpret_cast<void*>(out), &st, sizeof st) ? 0 : -EFAULT);
      counts.stats = 1;
    }
  } else if (nr == SYS_dup || nr == SYS_dup3
#ifdef SYS_dup2
             || nr == SYS_dup2
#endif
  ) {
    if (session_of(args[0]) == nullptr) {
      run_as_is();
    } else if (nr == SYS_dup) {
      duplicate(args[0], free_fd(pid, kFirstFd), false);
    } else {
      const auto new_fd = static_cast<int>(args[1]);
      const bool same = (args[0] & 0xFFFFFFFFU) == (args[1] & 0xFFFFFFFFU);
      if (new_fd < 0)
        answer(-EBADF);
      else if (same)
        answer(nr == SYS_dup3 ? -EINVAL : new_fd);  // dup2(fd, fd) is fd; dup3 refuses it
      else if (nr == SYS_dup3 && (args[2] & ~static_cast<std::uint64_t>(O_CLOEXEC)) != 0)
        answer(-EINVAL);
      else
        duplicate(args[0], static_cast<unsigned>(new_fd),
                  nr == SYS_dup3 && (args[2] & O_CLOEXEC) != 0);
    }
  } else if (nr == SYS_fcntl) {
    const auto cmd = static_cast<int>(args[1]);
    if ((cmd == F_DUPFD || cmd == F_DUPFD_CLOEXEC) && session_of(args[0]) != nullptr) {
      const auto from = static_cast<long>(args[2]);
      if (from < 0 || from >= static_cast<long>(kFdLimit))
        answer(-EINVAL);
      else
        duplicate(args[0], free_fd(pid, static_cast<unsigned>(from)), cmd == F_DUPFD_CLOEXEC);
    } else {
      run_as_is();
    }
  } else if (clock_ && serve_time(n, memory, counts, answer, run_as_is)) {
    // (a clock read, a sleep, or what one clock cannot serve: target_clock.hpp)
  } else {
    run_as_is();  // (not in the filter)
  }

  if (memory.failure() != 0 && memory.failure() != ESRCH && counts.refused.empty())
    counts.refused = "the seccomp bridge cannot read the controller's memory (pid " +
                     std::to_string(pid) + "): " + std::strerror(memory.failure()) +
                     " (a program that made itself undumpable, prctl(PR_SET_DUMPABLE, 0), or "
                     "one of another user); its device calls failed with EIO";
  const std::lock_guard lock(mutex_);
  report_.notifications += counts.notifications;
  report_.continued += counts.continued;
  report_.opens += counts.opens;
  report_.ioctls += counts.ioctls;
  report_.reads += counts.reads;
  report_.writes += counts.writes;
  report_.stats += counts.stats;
  report_.dups += counts.dups;
  report_.missing_bus += counts.missing_bus;
  report_.gone += counts.gone;
  report_.clock_reads += counts.clock_reads;
  report_.sleeps += counts.sleeps;
  if (clock_ && clock_->stops().size() != report_.stop_signals.size())
    report_.stop_signals = clock_->stops();
  for (auto& note : counts.notes)
    if (std::find(report_.notes.begin(), report_.notes.end(), note) == report_.notes.end())
      report_.notes.push_back(std::move(note));
  if (!counts.refused.empty() && report_.refused.empty()) {
    report_.refused = counts.refused;
    // The engine records it too, as the preload's refusal: a served run's verdict is INVALID.
    protocol::wire::Frame request{
        0, protocol::wire::Note{protocol::wire::kServerClock, "refused", report_.refused}};
    protocol::wire::Frame reply;
    std::string error;
    transport_.call(request, reply, std::chrono::milliseconds(2000), error);
  }
  if (!counts.error.empty() && report_.error.empty()) report_.error = counts.error;
}

}  // namespace hil::bridge::seccomp
