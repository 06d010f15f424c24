// SPDX-License-Identifier: MIT
// libhil_preload.so: serves /dev/i2c-N for the buses the emulator declares, inside an
// unchanged, dynamically linked program (LD_PRELOAD). Only file descriptors it opened are
// touched; everything else goes to the next definition (libc) via dlsym(RTLD_NEXT).
//
// Environment: HIL_CONNECT=unix:PATH|tcp:HOST:PORT (set by `hil exec`), or HIL_SCENARIO (+
// HIL_RUN_DIR, set by `hil run`) for the in-process engine; HIL_TIME=virtual also serves time
// (virtual_time.cpp). Without any of them the library is inert. Each open of /dev/i2c-N returns a real eventfd (so dup, fcntl, poll and close
// behave) that stands for an i2c-dev file; /sys/class/i2c-dev is remapped to a private
// directory listing the emulated adapters so `i2cdetect -l` finds them.
#include <dirent.h>
#include <dlfcn.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdarg.h>
#include <sys/eventfd.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>

#include "bridge/preload/i2c_session.hpp"
#include "bridge/preload/real_sync.hpp"
#include "bridge/preload/runtime.hpp"

#define HIL_EXPORT extern "C" __attribute__((visibility("default")))

namespace hil::bridge {
namespace {

template <typename F>
F next_symbol(const char* name) {
  return reinterpret_cast<F>(dlsym(RTLD_NEXT, name));
}

#define HIL_REAL(name) \
  static const auto real_##name = next_symbol<decltype(&::name)>(#name)

using OpenFn = int (*)(const char*, int, ...);
using OpenatFn = int (*)(int, const char*, int, ...);

/// The runtime's requests as a Transport, for the I2C sessions' Link.
class RuntimeTransport final : public Transport {
 public:
  int call(protocol::wire::Frame& request, protocol::wire::Frame& reply, std::chrono::milliseconds timeout,
           std::string& error) override {
    return PreloadRuntime::get().call(request, reply, timeout, error);
  }
};

/// Process-wide state. Leaked on purpose: interposed calls may arrive during exit.
struct State {
  real::Mutex mutex;  // libc's: the bridge's own locks are not the controller's to schedule
  RuntimeTransport transport;
  Link link{transport};
  std::unordered_map<int, std::shared_ptr<I2cSession>> sessions;
  std::atomic<int> session_count{0};
  std::string sysfs_root;  // private /sys stand-in, created on first use
  pid_t sysfs_owner = 0;
};

State& state() {
  static State* s = new State;
  return *s;
}

/// True if an engine is configured (a `hil serve` socket or an in-process scenario), as the
/// environment said when the library loaded (the in-process engine removes HIL_SCENARIO).
bool configured() { return PreloadRuntime::get().configured(); }

/// The engine's bus and board list, starting it or connecting on first use; nullptr (the
/// runtime printed why) if there is none.
const protocol::wire::HelloReply* engine_hello() {
  std::string error;
  return PreloadRuntime::get().hello(error);
}

/// N if `path` is exactly /dev/i2c-N.
std::optional<int> i2c_bus_number(const char* path) {
  if (path == nullptr || std::strncmp(path, "/dev/i2c-", 9) != 0) return std::nullopt;
  const char* p = path + 9;
  if (*p == '\0') return std::nullopt;
  int n = 0;
  for (; *p != '\0'; ++p) {
    if (*p < '0' || *p > '9' || n > 1000) return std::nullopt;
    n = n * 10 + (*p - '0');
  }
  return n;
}

enum : int { kNotOurs = -2 };

/// Opens an emulated bus: fd >= 0, -1 with errno set, or kNotOurs.
int open_bus(const char* path, int flags) {
  const auto n = i2c_bus_number(path);
  if (!n || !configured()) return kNotOurs;
  State& s = state();
  std::lock_guard lock(s.mutex);
  const auto* hello = engine_hello();
  if (hello == nullptr) {
    errno = ENODEV;
    return -1;
  }
  for (const auto& bus : hello->buses) {
    if (bus.number != *n) continue;
    int efd_flags = 0;
    if ((flags & O_CLOEXEC) != 0) efd_flags |= EFD_CLOEXEC;
    if ((flags & O_NONBLOCK) != 0) efd_flags |= EFD_NONBLOCK;
    // Counter 1: poll() reports the fd readable and writable, as i2c-dev's default poll does.
    const int fd = ::eventfd(1, efd_flags);
    if (fd < 0) return -1;
    s.sessions[fd] = std::make_shared<I2cSession>(s.link, bus.number, bus.profile);
    s.session_count.store(static_cast<int>(s.sessions.size()), std::memory_order_release);
    return fd;
  }
  return kNotOurs;
}

std::shared_ptr<I2cSession> find_session(int fd) {
  State& s = state();
  if (s.session_count.load(std::memory_order_acquire) == 0) return nullptr;
  std::lock_guard lock(s.mutex);
  const auto it = s.sessions.find(fd);
  return it == s.sessions.end() ? nullptr : it->second;
}

void forget(int fd) {
  State& s = state();
  if (s.session_count.load(std::memory_order_acquire) == 0) return;
  std::lock_guard lock(s.mutex);
  s.sessions.erase(fd);
  s.session_count.store(static_cast<int>(s.sessions.size()), std::memory_order_release);
}

void share(int from, int to) {
  if (to < 0) return;
  State& s = state();
  std::lock_guard lock(s.mutex);
  const auto it = s.sessions.find(from);
  if (it == s.sessions.end()) {
    s.sessions.erase(to);
  } else {
    s.sessions[to] = it->second;
  }
  s.session_count.store(static_cast<int>(s.sessions.size()), std::memory_order_release);
}

void remove_sysfs() {
  State& s = state();
  if (!s.sysfs_root.empty() && s.sysfs_owner == ::getpid()) {
    std::error_code ec;
    std::filesystem::remove_all(s.sysfs_root, ec);
  }
}

/// Maps /sys/class/i2c-dev[/...] into a private directory that lists the emulated buses.
/// Returns the rewritten path, or nullopt to leave `path` alone.
std::optional<std::string> remap_sysfs(const char* path) {
  static constexpr char kPrefix[] = "/sys/class/i2c-dev";
  if (path == nullptr || !configured()) return std::nullopt;
  if (std::strncmp(path, kPrefix, sizeof(kPrefix) - 1) != 0) return std::nullopt;
  const char tail = path[sizeof(kPrefix) - 1];
  if (tail != '\0' && tail != '/') return std::nullopt;
  State& s = state();
  std::lock_guard lock(s.mutex);
  if (s.sysfs_root.empty()) {
    const auto* hello = engine_hello();
    if (hello == nullptr) return std::nullopt;
    const char* tmp = std::getenv("TMPDIR");
    std::string templ = std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/hil-sysfs-XXXXXX";
    if (::mkdtemp(templ.data()) == nullptr) return std::nullopt;
    std::error_code ec;
    for (const auto& bus : hello->buses) {
      const std::string dir = templ + "/class/i2c-dev/i2c-" + std::to_string(bus.number);
      std::filesystem::create_directories(dir, ec);
      std::ofstream(dir + "/name") << bus.name << "\n";
      std::ofstream(dir + "/dev") << "89:" << int{bus.number} << "\n";
    }
    s.sysfs_root = templ;
    s.sysfs_owner = ::getpid();
    std::atexit(remove_sysfs);
  }
  return s.sysfs_root + "/class/i2c-dev" + (path + sizeof(kPrefix) - 1);
}

void after_fork_in_child() {
  // Sessions stay: the child inherited the fds. The runtime drops the parent's connection.
  PreloadRuntime::get().after_fork_child();
  state().sysfs_owner = 0;
}

[[gnu::constructor]] void install() {
  PreloadRuntime::get();  // reads the environment before the program can change it
  pthread_atfork(nullptr, nullptr, after_fork_in_child);
}

/// After every atexit handler (the controller's "motors off" included): end the run.
[[gnu::destructor]] void finish() { PreloadRuntime::get().finalize(); }

int open_common(const char* path, int flags, mode_t mode, int dirfd, bool at, bool large) {
  const int ours = open_bus(path, flags);
  if (ours != kNotOurs) return ours;
  const auto mapped = remap_sysfs(path);
  const char* p = mapped ? mapped->c_str() : path;
  if (at) {
    static const auto real_openat = next_symbol<OpenatFn>("openat");
    static const auto real_openat64 = next_symbol<OpenatFn>("openat64");
    return (large ? real_openat64 : real_openat)(dirfd, p, flags, mode);
  }
  static const auto real_open = next_symbol<OpenFn>("open");
  static const auto real_open64 = next_symbol<OpenFn>("open64");
  return (large ? real_open64 : real_open)(p, flags, mode);
}

mode_t mode_arg(int flags, va_list ap) {
  return ((flags & O_CREAT) != 0 || (flags & O_TMPFILE) == O_TMPFILE) ? static_cast<mode_t>(va_arg(ap, int)) : 0;
}

}  // namespace
}  // namespace hil::bridge

using namespace hil::bridge;

HIL_EXPORT int open(const char* path, int flags, ...) {
  va_list ap;
  va_start(ap, flags);
  const mode_t mode = mode_arg(flags, ap);
  va_end(ap);
  return open_common(path, flags, mode, AT_FDCWD, false, false);
}
HIL_EXPORT int open64(const char* path, int flags, ...) {
  va_list ap;
  va_start(ap, flags);
  const mode_t mode = mode_arg(flags, ap);
  va_end(ap);
  return open_common(path, flags, mode, AT_FDCWD, false, true);
}
HIL_EXPORT int openat(int dirfd, const char* path, int flags, ...) {
  va_list ap;
  va_start(ap, flags);
  const mode_t mode = mode_arg(flags, ap);
  va_end(ap);
  return open_common(path, flags, mode, dirfd, true, false);
}
HIL_EXPORT int openat64(int dirfd, const char* path, int flags, ...) {
  va_list ap;
  va_start(ap, flags);
  const mode_t mode = mode_arg(flags, ap);
  va_end(ap);
  return open_common(path, flags, mode, dirfd, true, true);
}
// _FORTIFY_SOURCE variants (no mode argument).
HIL_EXPORT int __open_2(const char* path, int flags) { return open_common(path, flags, 0, AT_FDCWD, false, false); }
HIL_EXPORT int __open64_2(const char* path, int flags) { return open_common(path, flags, 0, AT_FDCWD, false, true); }
HIL_EXPORT int __openat_2(int dirfd, const char* path, int flags) { return open_common(path, flags, 0, dirfd, true, false); }
HIL_EXPORT int __openat64_2(int dirfd, const char* path, int flags) { return open_common(path, flags, 0, dirfd, true, true); }

HIL_EXPORT FILE* fopen(const char* path, const char* mode) {
  HIL_REAL(fopen);
  const auto mapped = remap_sysfs(path);
  return real_fopen(mapped ? mapped->c_str() : path, mode);
}
HIL_EXPORT FILE* fopen64(const char* path, const char* mode) {
  static const auto real = next_symbol<FILE* (*)(const char*, const char*)>("fopen64");
  const auto mapped = remap_sysfs(path);
  return real(mapped ? mapped->c_str() : path, mode);
}
HIL_EXPORT DIR* opendir(const char* path) {
  HIL_REAL(opendir);
  const auto mapped = remap_sysfs(path);
  return real_opendir(mapped ? mapped->c_str() : path);
}

HIL_EXPORT int close(int fd) {
  HIL_REAL(close);
  forget(fd);
  PreloadRuntime::get().timer_forget(fd);
  return real_close(fd);
}

HIL_EXPORT int ioctl(int fd, unsigned long request, ...) noexcept {
  va_list ap;
  va_start(ap, request);
  const unsigned long arg = va_arg(ap, unsigned long);
  va_end(ap);
  const auto session = find_session(fd);
  if (!session) {
    static const auto real = next_symbol<int (*)(int, unsigned long, ...)>("ioctl");
    return real(fd, request, arg);
  }
  long r = -EIO;
  try {
    r = session->ioctl(request, arg);
  } catch (...) {
    r = -EIO;  // an exception must never unwind into the caller's C code
  }
  PreloadRuntime::get().deliver_pending();
  if (r >= 0) return static_cast<int>(r);
  errno = static_cast<int>(-r);
  return -1;
}

HIL_EXPORT ssize_t read(int fd, void* buf, size_t count) {
  const auto session = find_session(fd);
  long r = -EIO;
  if (!session) {
    PreloadRuntime& rt = PreloadRuntime::get();
    if (!rt.is_timer(fd)) {
      HIL_REAL(read);
      return real_read(fd, buf, count);
    }
    r = rt.timer_read(fd, buf, count);  // a virtual-time timerfd
  } else {
    try {
      r = session->read(buf, count);
    } catch (...) {
      r = -EIO;
    }
  }
  PreloadRuntime::get().deliver_pending();
  if (r >= 0) return r;
  errno = static_cast<int>(-r);
  return -1;
}
HIL_EXPORT ssize_t __read_chk(int fd, void* buf, size_t count, size_t buflen) {
  if (count > buflen) std::abort();  // what glibc's own check does
  return read(fd, buf, count);
}

HIL_EXPORT ssize_t write(int fd, const void* buf, size_t count) {
  const auto session = find_session(fd);
  if (!session) {
    HIL_REAL(write);
    return real_write(fd, buf, count);
  }
  long r = -EIO;
  try {
    r = session->write(buf, count);
  } catch (...) {
    r = -EIO;
  }
  PreloadRuntime::get().deliver_pending();
  if (r >= 0) return r;
  errno = static_cast<int>(-r);
  return -1;
}

HIL_EXPORT int dup(int fd) {
  HIL_REAL(dup);
  const int r = real_dup(fd);
  if (r >= 0 && find_session(fd)) share(fd, r);
  return r;
}
HIL_EXPORT int dup2(int fd, int fd2) {
  HIL_REAL(dup2);
  const int r = real_dup2(fd, fd2);
  if (r >= 0 && r != fd) share(fd, r);
  return r;
}
HIL_EXPORT int dup3(int fd, int fd2, int flags) {
  HIL_REAL(dup3);
  const int r = real_dup3(fd, fd2, flags);
  if (r >= 0) share(fd, r);
  return r;
}

namespace {
int fcntl_common(int fd, int cmd, unsigned long arg, const char* name) {
  using FcntlFn = int (*)(int, int, ...);
  static const auto real_fcntl = next_symbol<FcntlFn>("fcntl");
  static const auto real_fcntl64 = next_symbol<FcntlFn>("fcntl64");
  const FcntlFn real = (std::strcmp(name, "fcntl64") == 0 && real_fcntl64 != nullptr) ? real_fcntl64 : real_fcntl;
  PreloadRuntime& rt = PreloadRuntime::get();
  if (rt.has_timers()) {
    // A virtual timerfd's eventfd stays non-blocking; its blocking mode is kept by the runtime.
    if (const auto clear = rt.timer_fcntl(fd, cmd, arg)) {
      const int flags = real(fd, cmd, arg);
      return flags < 0 ? flags : flags & ~*clear;
    }
    if (cmd == F_SETFL && rt.is_timer(fd)) return real(fd, cmd, arg | O_NONBLOCK);
  }
  const int r = real(fd, cmd, arg);
  if (r >= 0 && (cmd == F_DUPFD || cmd == F_DUPFD_CLOEXEC) && find_session(fd)) share(fd, r);
  return r;
}
}  // namespace

HIL_EXPORT int fcntl(int fd, int cmd, ...) {
  va_list ap;
  va_start(ap, cmd);
  const unsigned long arg = va_arg(ap, unsigned long);
  va_end(ap);
  return fcntl_common(fd, cmd, arg, "fcntl");
}
HIL_EXPORT int fcntl64(int fd, int cmd, ...) {
  va_list ap;
  va_start(ap, cmd);
  const unsigned long arg = va_arg(ap, unsigned long);
  va_end(ap);
  return fcntl_common(fd, cmd, arg, "fcntl64");
}

// A program that ends with _exit()/_Exit() skips atexit handlers and destructors, where the run
// is finalised: finalise it here first (the in-process engine's results, the bridge report).
HIL_EXPORT void _exit(int status) {
  static const auto real = next_symbol<void (*)(int)>("_exit");
  PreloadRuntime::get().finalize();
  real(status);
  __builtin_unreachable();
}
HIL_EXPORT void _Exit(int status) { _exit(status); }
