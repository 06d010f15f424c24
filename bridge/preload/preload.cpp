// SPDX-License-Identifier: MIT
// libhil_preload.so: serves /dev/i2c-N for the buses the emulator declares, inside an
// unchanged, dynamically linked program (LD_PRELOAD). Only file descriptors it opened are
// touched; everything else goes to the next definition (libc) via dlsym(RTLD_NEXT).
//
// Environment: HIL_CONNECT=unix:PATH|tcp:HOST:PORT (set by `hil exec`), or HIL_SCENARIO (+
// HIL_RUN_DIR, set by `hil run`) for the in-process engine; HIL_TIME=virtual also serves time
// (virtual_time.cpp) and threads (threads.cpp). Without any of them the library is inert.
//
// Each open of /dev/i2c-N returns a real eventfd (so dup, fcntl, poll and close behave) that
// stands for an i2c-dev file, with the file semantics of the kernel's (docs/virtual-time.md does
// not apply here; see bridge/README-preload in the README "What the bridge serves"): read and
// write need the open mode, the VFS ioctls work, fstat/stat/access/statx see a character device
// 89:N, fopen() gives a stream over the device, a bad user pointer is EFAULT. Closes the
// bridge cannot see (fclose of an fdopen'ed stream, syscall(SYS_close), close_range) are
// interposed too, so a descriptor number never stays routed to a bus once it is a real file.
// /sys/class/i2c-dev is remapped to a private directory listing the emulated adapters.
//
// Lock order (no deadlock): State (fd table) → I2cSession → Link → the runtime. Nothing that
// runs under the runtime's lock (the in-process engine, finalize) comes back through these
// interposers: with t_in_runtime set they go straight to libc. ThreadSanitizer checks this
// order, with these interposers linked into the exit-race probe (tests/CMakeLists.txt,
// exit_race_tsan; TSan's lock-order-inversion report is its deadlock detector).
#include <dirent.h>
#include <dlfcn.h>
#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <pthread.h>
#include <stdarg.h>
#include <sys/eventfd.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <climits>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "bridge/comedi/comedi_file.hpp"
#include "bridge/preload/i2c_dev_stat.hpp"
#include "bridge/preload/i2c_path.hpp"
#include "bridge/preload/i2c_session.hpp"
#include "bridge/preload/preload_runtime.hpp"
#include "bridge/preload/real_sync.hpp"
#include "bridge/preload/user_memory.hpp"

#define HIL_EXPORT extern "C" __attribute__((visibility("default")))

namespace hil::bridge {
namespace {

template <typename F>
F next_symbol(const char* name) {
  return reinterpret_cast<F>(dlsym(RTLD_NEXT, name));
}

#define HIL_REAL(name) static const auto real_##name = next_symbol<decltype(&::name)>(#name)

using OpenFn = int (*)(const char*, int, ...);
using OpenatFn = int (*)(int, const char*, int, ...);

/// i2c-dev's character-device major number (Documentation/admin-guide/devices.txt).

/// The runtime's requests as a Transport, for the I2C sessions' Link.
class RuntimeTransport final : public Transport {
 public:
  int call(protocol::wire::Frame& request, protocol::wire::Frame& reply,
           std::chrono::milliseconds timeout, std::string& error) override {
    return PreloadRuntime::get().call(request, reply, timeout, error);
  }
};

/// One open emulated i2c-dev file (shared by the descriptors dup'ed from it, as one open file
/// description is in the kernel).
struct OpenBus {
  std::shared_ptr<I2cSession> session;   ///< /dev/i2c-N, or
  std::shared_ptr<comedi::File> comedi;  ///< /dev/comediN (bus = kComediBase + N)
  int bus = 0;
  int flags = O_RDWR;  ///< the open flags (access mode and status flags)
};

/// Process-wide state. Leaked on purpose: interposed calls may arrive during exit.
struct State {
  real::Mutex mutex;  // libc's: the bridge's own locks are not the controller's to schedule
  RuntimeTransport transport;
  Link link{transport};
  std::unordered_map<int, std::shared_ptr<OpenBus>> fds;
  std::atomic<int> fd_count{0};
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

/// `p` with what the compiler knows about it forgotten: glibc declares many path and buffer
/// arguments nonnull, but a program may pass NULL, and the kernel answers EFAULT then.
template <typename T>
T* launder(T* p) {
  asm volatile("" : "+r"(p));
  return p;
}

/// An AT_EMPTY_PATH call on the descriptor itself ("" as the path).
bool empty_path(int flags, const char* path) {
  path = launder(path);
  std::string text;
  return (flags & AT_EMPTY_PATH) != 0 && user::string(path, text, 1) && text.empty();
}

/// N if `path` (relative to `dirfd`) names /dev/i2c-N, as the kernel's path walk would:
/// "/dev//i2c-1", "//dev/i2c-1", "i2c-1" in /dev, an alias in /dev (a udev rule's /dev/imu ->
/// i2c-1) and a symbolic link anywhere that ends there do; "/dev/i2c-01" does not.
/// `follow_last`: false for lstat, which looks at a last-component link itself.
std::optional<int> i2c_bus_number(int dirfd, const char* path, bool follow_last) {
  // The program's pointer may be bad (the real call then says EFAULT): read it as the kernel would.
  std::string text;
  if (!user::string(launder(path), text, PATH_MAX) || text.empty()) return std::nullopt;
  struct KeepErrno {  // (the looks below are ours, not the program's call)
    int saved = errno;
    ~KeepErrno() { errno = saved; }
  } keep;
  // The cheap test first: every call of open() comes here. A path that does not spell /dev or
  // i2c- can still reach the bus through a symbolic link; then its target is a character device
  // of major 89 (a machine with the real bus) or missing (one without): only such a path is
  // walked (one stat more for the other opens of a program that are not under /dev).
  const bool spelled = text[0] == '/' ? text.rfind("/dev/", 0) == 0
                                      : text.find("i2c-") != std::string::npos ||
                                            text.find("comedi") != std::string::npos;
  if (!spelled) {
    struct stat st {};
    const long r =
        ::syscall(SYS_newfstatat, dirfd, text.c_str(), &st, follow_last ? 0 : AT_SYMLINK_NOFOLLOW);
    const bool maybe = r != 0 ? errno == ENOENT
                              : S_ISCHR(st.st_mode) && (major(st.st_rdev) == kI2cMajor ||
                                                        major(st.st_rdev) == kComediMajor);
    if (!maybe) return std::nullopt;
  }
  std::string base = "/";
  if (text[0] != '/') {
    base = read_link(dirfd == AT_FDCWD ? std::string("/proc/self/cwd")
                                       : "/proc/self/fd/" + std::to_string(dirfd));
    if (base.empty() || base[0] != '/') return std::nullopt;
  }
  bool trailing_slash = false;
  std::string full;
  if (follow_last) {
    full = resolve_path("", base, text, trailing_slash).value_or(text);
  } else {
    // lstat: the directories on the way resolved, the last component as it is.
    const auto slash = text.find_last_of('/');
    const std::string dir = slash == std::string::npos ? "." : text.substr(0, slash + 1);
    const auto parent = resolve_path("", base, dir, trailing_slash);
    if (!parent) return std::nullopt;
    full = (*parent == "/" ? "" : *parent) + "/" +
           text.substr(slash == std::string::npos ? 0 : slash + 1);
  }
  if (trailing_slash) return std::nullopt;  // (the real call says ENOTDIR)
  if (const auto minor = comedi_minor_of(full)) return kComediBase + *minor;
  return i2c_bus_of(full);
}

enum : int { kNotOurs = -2 };

/// A bus the run's rig does not declare: under the bridge the rig is the whole machine, so
/// /dev/i2c-N does not exist (ENOENT), even where a real one does; said once per bus.
int no_such_bus(int n) {
  static std::atomic<std::uint64_t> said{0}, said_comedi{0};
  const bool comedi = n >= kComediBase;
  const int k = comedi ? n - kComediBase : n;
  auto& mask = comedi ? said_comedi : said;
  if (k >= 0 && k < 64 && (mask.fetch_or(1ull << k) & (1ull << k)) == 0) {
    std::string declared;
    if (const auto* h = engine_hello()) {
      if (comedi) {
        for (std::size_t i = 0; i < h->boards.size(); ++i)
          declared += (declared.empty() ? "/dev/comedi" : ", /dev/comedi") + std::to_string(i) +
                      " (" + h->boards[i].name + ")";
      } else {
        for (const auto& b : h->buses)
          declared += (declared.empty() ? "/dev/i2c-" : ", /dev/i2c-") + std::to_string(b.number);
      }
    }
    const std::string detail =
        (comedi ? "/dev/comedi" : "/dev/i2c-") + std::to_string(k) +
        (comedi ? " is not a DAQ board of the rig (ENOENT); the rig declares "
                : " is not a bus of the rig (ENOENT); the rig declares ") +
        (declared.empty() ? std::string("none") : declared);
    PreloadRuntime::get().record(comedi ? "no_such_board" : "no_such_bus",
                                 static_cast<std::uint64_t>(k), detail);
    const std::string line = "hil-bridge: " + detail + "\n";
    if (::write(STDERR_FILENO, line.data(), line.size()) < 0) {
      // (nothing to do: the event is in the run's events)
    }
  }
  errno = ENOENT;
  return -1;
}

int open_declared_bus(State& s, int n, int flags);

/// Opens an emulated bus: fd >= 0, -1 with errno set, or kNotOurs.
int open_bus(int dirfd, const char* path, int flags) {
  const auto n = i2c_bus_number(dirfd, path, (flags & O_NOFOLLOW) == 0);
  if (!n || !configured()) return kNotOurs;
  {
    State& s = state();
    std::lock_guard lock(s.mutex);
    const int fd = open_declared_bus(s, *n, flags);
    if (fd != kNotOurs) return fd;
  }
  return no_such_bus(*n);
}

/// open_bus under the fd table's lock: the bus if the engine declares it, else kNotOurs.
int open_declared_bus(State& s, int n, int flags) {
  const auto* hello = engine_hello();
  if (hello == nullptr) {
    errno = ENODEV;
    return -1;
  }
  auto open = std::make_shared<OpenBus>();
  open->bus = n;
  if (n >= kComediBase) {
    const auto minor = static_cast<std::size_t>(n - kComediBase);
    if (minor >= hello->boards.size()) return kNotOurs;
    open->comedi = std::make_shared<comedi::File>(
        comedi::device(PreloadRuntime::get(), hello->boards[minor].name, static_cast<int>(minor)));
  } else {
    for (const auto& bus : hello->buses)
      if (bus.number == n)
        open->session = std::make_shared<I2cSession>(s.link, bus.number, bus.profile);
    if (!open->session) return kNotOurs;
  }
  // What the kernel says about an existing character device.
  if ((flags & O_CREAT) != 0 && (flags & O_EXCL) != 0) {
    errno = EEXIST;
    return -1;
  }
  if ((flags & O_DIRECTORY) != 0) {
    errno = ENOTDIR;
    return -1;
  }
  int efd_flags = 0;
  if ((flags & O_CLOEXEC) != 0) efd_flags |= EFD_CLOEXEC;
  if ((flags & O_NONBLOCK) != 0) efd_flags |= EFD_NONBLOCK;
  // Counter 1: poll() reports the fd readable and writable, as i2c-dev's default poll does.
  const int fd = ::eventfd(1, efd_flags);
  if (fd < 0) return -1;
  open->flags = flags & ~(O_CREAT | O_EXCL | O_NOCTTY | O_TRUNC | O_CLOEXEC);
  s.fds[fd] = std::move(open);
  s.fd_count.store(static_cast<int>(s.fds.size()), std::memory_order_release);
  return fd;
}

std::shared_ptr<OpenBus> find(int fd) {
  State& s = state();
  if (s.fd_count.load(std::memory_order_acquire) == 0 || t_in_runtime) return nullptr;
  std::lock_guard lock(s.mutex);
  const auto it = s.fds.find(fd);
  return it == s.fds.end() ? nullptr : it->second;
}

// Under the runtime's lock (t_in_runtime) the fd table is never touched: that would take the
// State lock after the runtime's, against the lock order (the runtime's own files are not buses).
// A file's last descriptor gone is its release (a comedi command cancelled at the engine): done
// after the table's lock is let go, as any call of the engine is.
void forget(int fd) {
  State& s = state();
  if (s.fd_count.load(std::memory_order_acquire) == 0 || t_in_runtime) return;
  std::shared_ptr<OpenBus> gone;
  std::lock_guard lock(s.mutex);
  if (const auto it = s.fds.find(fd); it != s.fds.end()) {
    gone = std::move(it->second);
    s.fds.erase(it);
  }
  s.fd_count.store(static_cast<int>(s.fds.size()), std::memory_order_release);
}

void forget_range(unsigned first, unsigned last) {
  State& s = state();
  if (s.fd_count.load(std::memory_order_acquire) == 0 || t_in_runtime) return;
  std::vector<std::shared_ptr<OpenBus>> gone;
  std::lock_guard lock(s.mutex);
  std::erase_if(s.fds, [&](auto& e) {
    const bool in = e.first >= 0 && static_cast<unsigned>(e.first) >= first &&
                    static_cast<unsigned>(e.first) <= last;
    if (in) gone.push_back(std::move(e.second));
    return in;
  });
  s.fd_count.store(static_cast<int>(s.fds.size()), std::memory_order_release);
}

/// A real call returned `fd`: if the table still routes that number to a bus, its emulated file
/// was closed behind the bridge's back (a close it could not see), and the number is real now.
int fresh(int fd) {
  if (fd >= 0 && state().fd_count.load(std::memory_order_acquire) != 0) forget(fd);
  return fd;
}

void share(int from, int to) {
  if (to < 0 || t_in_runtime) return;
  State& s = state();
  std::shared_ptr<OpenBus> replaced;  // (released after the lock, as in forget())
  std::lock_guard lock(s.mutex);
  const auto it = s.fds.find(from);
  if (const auto old = s.fds.find(to); old != s.fds.end()) replaced = old->second;
  if (it == s.fds.end()) {
    s.fds.erase(to);
  } else {
    s.fds[to] = it->second;
  }
  s.fd_count.store(static_cast<int>(s.fds.size()), std::memory_order_release);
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
std::optional<std::string> remap_sysfs(const char* raw) {
  static constexpr char kPrefix[] = "/sys/class/i2c-dev";
  std::string text;
  if (!configured() || !user::string(launder(raw), text, PATH_MAX)) return std::nullopt;
  const char* path = text.c_str();
  if (std::strncmp(path, kPrefix, sizeof(kPrefix) - 1) != 0) return std::nullopt;
  const char tail = path[sizeof(kPrefix) - 1];
  if (tail != '\0' && tail != '/') return std::nullopt;
  State& s = state();
  std::lock_guard lock(s.mutex);
  if (s.sysfs_root.empty()) {
    const auto* hello = engine_hello();
    if (hello == nullptr) return std::nullopt;
    const char* tmp = std::getenv("TMPDIR");
    std::string templ =
        std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/hil-sysfs-XXXXXX";
    if (::mkdtemp(templ.data()) == nullptr) return std::nullopt;
    std::error_code ec;
    InRuntime guard;  // these files are the bridge's own
    for (const auto& bus : hello->buses) {
      const std::string dir = templ + "/class/i2c-dev/i2c-" + std::to_string(bus.number);
      std::filesystem::create_directories(dir, ec);
      std::ofstream(dir + "/name") << bus.name << "\n";
      std::ofstream(dir + "/dev") << kI2cMajor << ":" << int{bus.number} << "\n";
    }
    s.sysfs_root = templ;
    s.sysfs_owner = ::getpid();
    std::atexit(remove_sysfs);
  }
  return s.sysfs_root + "/class/i2c-dev" + (path + sizeof(kPrefix) - 1);
}

void after_fork_in_child() {
  // Descriptors stay: the child inherited them. The runtime drops the parent's connection.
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
  if (!t_in_runtime) {
    const int ours = open_bus(dirfd, path, flags);
    if (ours != kNotOurs) return ours;
  }
  const auto mapped = t_in_runtime ? std::nullopt : remap_sysfs(launder(path));
  const char* p = mapped ? mapped->c_str() : path;
  if (at) {
    static const auto real_openat = next_symbol<OpenatFn>("openat");
    static const auto real_openat64 = next_symbol<OpenatFn>("openat64");
    return fresh((large ? real_openat64 : real_openat)(dirfd, p, flags, mode));
  }
  static const auto real_open = next_symbol<OpenFn>("open");
  static const auto real_open64 = next_symbol<OpenFn>("open64");
  return fresh((large ? real_open64 : real_open)(p, flags, mode));
}

mode_t mode_arg(int flags, va_list ap) {
  return ((flags & O_CREAT) != 0 || (flags & O_TMPFILE) == O_TMPFILE)
             ? static_cast<mode_t>(va_arg(ap, int))
             : 0;
}

/// The bus `fd` is an emulated file of, or -1.
int bus_of_fd(int fd) {
  const auto open = find(fd);
  return open ? open->bus : -1;
}

enum : int { kRealPath = -1, kNoSuchBus = -3 };

/// The bus `path` (relative to `dirfd`) is; kNoSuchBus for a /dev/i2c-N the rig does not
/// declare; kRealPath if not a bus path at all (then the real call answers).
int bus_of_path(int dirfd, const char* path, bool follow_last = true) {
  if (t_in_runtime) return kRealPath;
  const auto n = i2c_bus_number(dirfd, path, follow_last);
  if (!n || !configured()) return kRealPath;
  const auto* hello = engine_hello();
  if (hello == nullptr) return kRealPath;
  if (*n >= kComediBase)
    return static_cast<std::size_t>(*n - kComediBase) < hello->boards.size() ? *n : kNoSuchBus;
  for (const auto& bus : hello->buses)
    if (bus.number == *n) return bus.number;
  return kNoSuchBus;
}

/// stat(2) of an emulated bus, or ENOENT for one the rig does not declare.
template <typename Stat>
int stat_answer(Stat* st, int bus) {
  if (bus < 0) return errno = ENOENT, -1;
  fill_i2c_stat(st, bus);
  return 0;
}

/// access(2) of an emulated bus: readable and writable (as root), not executable.
int access_answer(int bus, int mode) {
  if (bus < 0) return errno = ENOENT, -1;
  return (mode & X_OK) != 0 ? (errno = EACCES, -1) : 0;
}

// --- stdio over an emulated bus (fopen("/dev/i2c-1")) -----------------------------------------

ssize_t cookie_read(void* cookie, char* buf, size_t size) {
  return ::read(static_cast<int>(reinterpret_cast<intptr_t>(cookie)), buf, size);
}
ssize_t cookie_write(void* cookie, const char* buf, size_t size) {
  return ::write(static_cast<int>(reinterpret_cast<intptr_t>(cookie)), buf, size);
}
int cookie_close(void* cookie) {
  return ::close(static_cast<int>(reinterpret_cast<intptr_t>(cookie)));
}

/// fopen of an emulated bus: a stream whose reads and writes are the device's (glibc's own
/// stream functions would read the eventfd behind it).
/// `ours`: the path is an emulated bus or one the rig does not declare (then the result, a
/// stream or nullptr with errno, is the answer); false: the real fopen answers.
FILE* open_stream(const char* path, const char* mode, bool& ours) {
  ours = mode != nullptr && bus_of_path(AT_FDCWD, path) != kRealPath;
  if (!ours) return nullptr;
  int flags = 0;
  const bool plus = std::strchr(mode, '+') != nullptr;
  switch (mode[0]) {
    case 'r':
      flags = plus ? O_RDWR : O_RDONLY;
      break;
    case 'w':
      flags = (plus ? O_RDWR : O_WRONLY) | O_CREAT | O_TRUNC;
      break;
    case 'a':
      flags = (plus ? O_RDWR : O_WRONLY) | O_CREAT | O_APPEND;
      break;
    default:
      errno = EINVAL;
      return nullptr;
  }
  if (std::strchr(mode, 'x') != nullptr) flags |= O_EXCL;
  if (std::strchr(mode, 'e') != nullptr) flags |= O_CLOEXEC;
  const int fd = open_bus(AT_FDCWD, path, flags);
  if (fd < 0) return nullptr;
  cookie_io_functions_t io{cookie_read, cookie_write, nullptr, cookie_close};
  FILE* f = ::fopencookie(reinterpret_cast<void*>(static_cast<intptr_t>(fd)), mode, io);
  if (f == nullptr) {
    forget(fd);
    ::syscall(SYS_close, fd);
    return nullptr;
  }
  f->_fileno = fd;  // fileno(f) is the device's descriptor (for its ioctls); the stream's I/O is
                    // the cookie's
  return f;
}

}  // namespace
}  // namespace hil::bridge

using namespace hil::bridge;

// --- opening
// --------------------------------------------------------------------------------------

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
HIL_EXPORT int __open_2(const char* path, int flags) {
  return open_common(path, flags, 0, AT_FDCWD, false, false);
}
HIL_EXPORT int __open64_2(const char* path, int flags) {
  return open_common(path, flags, 0, AT_FDCWD, false, true);
}
HIL_EXPORT int __openat_2(int dirfd, const char* path, int flags) {
  return open_common(path, flags, 0, dirfd, true, false);
}
HIL_EXPORT int __openat64_2(int dirfd, const char* path, int flags) {
  return open_common(path, flags, 0, dirfd, true, true);
}

HIL_EXPORT FILE* fopen(const char* path, const char* mode) {
  HIL_REAL(fopen);
  if (t_in_runtime) return real_fopen(path, mode);
  bool ours = false;
  if (FILE* f = open_stream(path, mode, ours); ours) return f;
  const auto mapped = remap_sysfs(path);
  FILE* f = real_fopen(mapped ? mapped->c_str() : path, mode);
  if (f != nullptr) fresh(::fileno(f));
  return f;
}
HIL_EXPORT FILE* fopen64(const char* path, const char* mode) { return fopen(path, mode); }
HIL_EXPORT DIR* opendir(const char* path) {
  HIL_REAL(opendir);
  const auto mapped = t_in_runtime ? std::nullopt : remap_sysfs(path);
  return real_opendir(mapped ? mapped->c_str() : path);
}

// --- what a path or a descriptor is -------------------------------------------------------------

HIL_EXPORT int stat(const char* path, struct stat* st) {
  HIL_REAL(stat);
  if (const int bus = bus_of_path(AT_FDCWD, path); bus != kRealPath) return stat_answer(st, bus);
  return real_stat(path, st);
}
HIL_EXPORT int stat64(const char* path, struct stat64* st) {
  HIL_REAL(stat64);
  if (const int bus = bus_of_path(AT_FDCWD, path); bus != kRealPath) return stat_answer(st, bus);
  return real_stat64(path, st);
}
HIL_EXPORT int lstat(const char* path, struct stat* st) {
  HIL_REAL(lstat);
  if (const int bus = bus_of_path(AT_FDCWD, path, false); bus != kRealPath)
    return stat_answer(st, bus);
  return real_lstat(path, st);
}
HIL_EXPORT int lstat64(const char* path, struct stat64* st) {
  HIL_REAL(lstat64);
  if (const int bus = bus_of_path(AT_FDCWD, path, false); bus != kRealPath)
    return stat_answer(st, bus);
  return real_lstat64(path, st);
}
HIL_EXPORT int fstat(int fd, struct stat* st) {
  HIL_REAL(fstat);
  if (const int bus = bus_of_fd(fd); bus != kRealPath) return stat_answer(st, bus);
  return real_fstat(fd, st);
}
HIL_EXPORT int fstat64(int fd, struct stat64* st) {
  HIL_REAL(fstat64);
  if (const int bus = bus_of_fd(fd); bus != kRealPath) return stat_answer(st, bus);
  return real_fstat64(fd, st);
}
HIL_EXPORT int fstatat(int dirfd, const char* path, struct stat* st, int flags) {
  HIL_REAL(fstatat);
  const int bus = empty_path(flags, path)
                      ? bus_of_fd(dirfd)
                      : bus_of_path(dirfd, path, (flags & AT_SYMLINK_NOFOLLOW) == 0);
  if (bus != kRealPath) return stat_answer(st, bus);
  return real_fstatat(dirfd, path, st, flags);
}
HIL_EXPORT int fstatat64(int dirfd, const char* path, struct stat64* st, int flags) {
  HIL_REAL(fstatat64);
  const int bus = empty_path(flags, path)
                      ? bus_of_fd(dirfd)
                      : bus_of_path(dirfd, path, (flags & AT_SYMLINK_NOFOLLOW) == 0);
  if (bus != kRealPath) return stat_answer(st, bus);
  return real_fstatat64(dirfd, path, st, flags);
}
HIL_EXPORT int statx(int dirfd, const char* path, int flags, unsigned mask, struct statx* st) {
  HIL_REAL(statx);
  const int bus = empty_path(flags, path)
                      ? bus_of_fd(dirfd)
                      : bus_of_path(dirfd, path, (flags & AT_SYMLINK_NOFOLLOW) == 0);
  if (bus != kRealPath) return bus < 0 ? (errno = ENOENT, -1) : (fill_i2c_statx(st, bus), 0);
  return real_statx(dirfd, path, flags, mask, st);
}
// Binaries built against glibc before 2.33 call the versioned wrappers.
#define HIL_VERSIONED_STAT(name, Stat, kind, what, of)                      \
  HIL_EXPORT int name(int ver, kind what, Stat* st) {                       \
    static const auto real = next_symbol<int (*)(int, kind, Stat*)>(#name); \
    if (const int bus = of; bus != kRealPath) return stat_answer(st, bus);  \
    return real(ver, what, st);                                             \
  }
HIL_VERSIONED_STAT(__xstat, struct stat, const char*, path, bus_of_path(AT_FDCWD, path))
HIL_VERSIONED_STAT(__lxstat, struct stat, const char*, path, bus_of_path(AT_FDCWD, path, false))
HIL_VERSIONED_STAT(__fxstat, struct stat, int, fd, bus_of_fd(fd))
HIL_VERSIONED_STAT(__xstat64, struct stat64, const char*, path, bus_of_path(AT_FDCWD, path))
HIL_VERSIONED_STAT(__lxstat64, struct stat64, const char*, path, bus_of_path(AT_FDCWD, path, false))
HIL_VERSIONED_STAT(__fxstat64, struct stat64, int, fd, bus_of_fd(fd))
#undef HIL_VERSIONED_STAT

HIL_EXPORT int access(const char* path, int mode) {
  HIL_REAL(access);
  if (const int bus = bus_of_path(AT_FDCWD, path); bus != kRealPath)
    return access_answer(bus, mode);
  return real_access(path, mode);
}
HIL_EXPORT int faccessat(int dirfd, const char* path, int mode, int flags) {
  HIL_REAL(faccessat);
  if (const int bus = bus_of_path(dirfd, path, (flags & AT_SYMLINK_NOFOLLOW) == 0);
      bus != kRealPath)
    return access_answer(bus, mode);
  return real_faccessat(dirfd, path, mode, flags);
}
HIL_EXPORT int euidaccess(const char* path, int mode) {
  HIL_REAL(euidaccess);
  if (const int bus = bus_of_path(AT_FDCWD, path); bus != kRealPath)
    return access_answer(bus, mode);
  return real_euidaccess(path, mode);
}
HIL_EXPORT int eaccess(const char* path, int mode) { return euidaccess(path, mode); }

// --- closing (also the ways the bridge would not otherwise see) ---------------------------------

HIL_EXPORT int close(int fd) {
  HIL_REAL(close);
  if (!t_in_runtime) {
    forget(fd);
    PreloadRuntime::get().timer_forget(fd);
  }
  return real_close(fd);
}

HIL_EXPORT int fclose(FILE* f) {
  HIL_REAL(fclose);
  // glibc's fclose closes through its own internal close: forget the number first.
  if (f != nullptr && !t_in_runtime) {
    const int fd = ::fileno(f);
    if (fd >= 0) {
      forget(fd);
      PreloadRuntime::get().timer_forget(fd);
    }
  }
  return real_fclose(f);
}

HIL_EXPORT int close_range(unsigned first, unsigned last, int flags) {
  static const auto real = next_symbol<int (*)(unsigned, unsigned, int)>("close_range");
  const int r = real != nullptr ? real(first, last, flags)
                                : static_cast<int>(::syscall(SYS_close_range, first, last, flags));
  if (r == 0 && (flags & CLOSE_RANGE_CLOEXEC) == 0) forget_range(first, last);
  return r;
}

HIL_EXPORT void closefrom(int lowfd) {
  static const auto real = next_symbol<void (*)(int)>("closefrom");
  if (lowfd >= 0) forget_range(static_cast<unsigned>(lowfd), ~0u);
  if (real != nullptr) real(lowfd);
}

HIL_EXPORT long syscall(long number, ...) {
  static const auto real = next_symbol<long (*)(long, ...)>("syscall");
  va_list ap;
  va_start(ap, number);
  long a[6];
  for (long& x : a) x = va_arg(ap, long);
  va_end(ap);
  const long r = real(number, a[0], a[1], a[2], a[3], a[4], a[5]);
  if (r >= 0 && !t_in_runtime) {
    // The descriptor calls a program may make itself: the table follows what they did.
    switch (number) {
      case SYS_close:
        forget(static_cast<int>(a[0]));
        break;
      case SYS_close_range:
        if ((a[2] & CLOSE_RANGE_CLOEXEC) == 0)
          forget_range(static_cast<unsigned>(a[0]), static_cast<unsigned>(a[1]));
        break;
#ifdef SYS_dup2  // not on arm64 (dup3 only)
      case SYS_dup2:
#endif
      case SYS_dup3:
        share(static_cast<int>(a[0]), static_cast<int>(r));
        break;
      default:
        break;
    }
  }
  return r;
}

// --- I/O
// --------------------------------------------------------------------------------------------

HIL_EXPORT int ioctl(int fd, unsigned long request, ...) noexcept {
  va_list ap;
  va_start(ap, request);
  const unsigned long arg = va_arg(ap, unsigned long);
  va_end(ap);
  static const auto real = next_symbol<int (*)(int, unsigned long, ...)>("ioctl");
  const auto open = find(fd);
  if (!open) return real(fd, request, arg);
  // The VFS answers these for every file before the driver sees them (do_vfs_ioctl).
  if (request == FIOCLEX || request == FIONCLEX || request == FIONBIO || request == FIOASYNC)
    return real(fd, request, arg);
  long r = -EIO;
  try {
    r = open->comedi ? open->comedi->ioctl(request, arg) : open->session->ioctl(request, arg);
  } catch (...) {
    r = -EIO;  // an exception must never unwind into the caller's C code
  }
  PreloadRuntime::get().deliver_pending();
  if (r >= 0) return static_cast<int>(r);
  errno = static_cast<int>(-r);
  return -1;
}

HIL_EXPORT ssize_t read(int fd, void* buf, size_t count) {
  HIL_REAL(read);
  if (t_in_runtime) return real_read(fd, buf, count);
  const auto open = find(fd);
  long r = -EIO;
  if (!open) {
    PreloadRuntime& rt = PreloadRuntime::get();
    if (!rt.is_timer(fd)) return real_read(fd, buf, count);
    r = rt.timer_read(fd, buf, count);  // a virtual-time timerfd
  } else if ((open->flags & O_ACCMODE) == O_WRONLY) {
    r = -EBADF;  // the VFS: not open for reading
  } else {
    try {
      if (open->comedi) {
        const long fl = ::syscall(SYS_fcntl, fd, F_GETFL);  // O_NONBLOCK however it was set
        r = open->comedi->read(buf, count, fl >= 0 && (fl & O_NONBLOCK) != 0);
      } else {
        r = open->session->read(buf, count);
      }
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
  HIL_REAL(write);
  const auto open = find(fd);
  if (!open) return real_write(fd, buf, count);
  long r = -EIO;
  if ((open->flags & O_ACCMODE) == O_RDONLY) {
    r = -EBADF;  // the VFS: not open for writing
  } else {
    try {
      r = open->comedi ? open->comedi->write(count) : open->session->write(buf, count);
    } catch (...) {
      r = -EIO;
    }
  }
  PreloadRuntime::get().deliver_pending();
  if (r >= 0) return r;
  errno = static_cast<int>(-r);
  return -1;
}

HIL_EXPORT int dup(int fd) {
  HIL_REAL(dup);
  const int r = real_dup(fd);
  if (r >= 0 && !t_in_runtime) share(fd, r);
  return r;
}
HIL_EXPORT int dup2(int fd, int fd2) {
  HIL_REAL(dup2);
  const int r = real_dup2(fd, fd2);
  if (r >= 0 && r != fd && !t_in_runtime) share(fd, r);
  return r;
}
HIL_EXPORT int dup3(int fd, int fd2, int flags) {
  HIL_REAL(dup3);
  const int r = real_dup3(fd, fd2, flags);
  if (r >= 0 && !t_in_runtime) share(fd, r);
  return r;
}

namespace {
int fcntl_common(int fd, int cmd, unsigned long arg, const char* name) {
  using FcntlFn = int (*)(int, int, ...);
  static const auto real_fcntl = next_symbol<FcntlFn>("fcntl");
  static const auto real_fcntl64 = next_symbol<FcntlFn>("fcntl64");
  const FcntlFn real =
      (std::strcmp(name, "fcntl64") == 0 && real_fcntl64 != nullptr) ? real_fcntl64 : real_fcntl;
  if (t_in_runtime) return real(fd, cmd, arg);
  PreloadRuntime& rt = PreloadRuntime::get();
  if (rt.has_timers()) {
    // A virtual timerfd's eventfd stays non-blocking; its blocking mode is kept by the runtime.
    if (const auto clear = rt.timer_fcntl(fd, cmd, arg)) {
      const int flags = real(fd, cmd, arg);
      return flags < 0 ? flags : flags & ~*clear;
    }
    if (cmd == F_SETFL && rt.is_timer(fd)) return real(fd, cmd, arg | O_NONBLOCK);
  }
  if (cmd == F_GETFL) {
    if (const auto open = find(fd)) {
      // The i2c-dev file's access mode as opened (O_RDWR, O_RDONLY, …), not the eventfd's; its
      // status flags (O_NONBLOCK, O_ASYNC … however set: F_SETFL, FIONBIO) are the eventfd's;
      // O_LARGEFILE as the kernel adds it for a 64-bit open.
      const int real_flags = real(fd, F_GETFL, 0);
      if (real_flags < 0) return real_flags;
      constexpr int kLargefile = 0100000;  // the kernel's O_LARGEFILE on x86-64 and AArch64
      return (open->flags & O_ACCMODE) | (real_flags & ~O_ACCMODE) | kLargefile;
    }
  }
  const int r = real(fd, cmd, arg);
  if (r >= 0 && (cmd == F_DUPFD || cmd == F_DUPFD_CLOEXEC)) share(fd, r);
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

// --- memory maps: what user::read/write checked there may have changed
// -----------------------------

namespace {
/// mmap of an emulated file: a comedi buffer; i2c-dev has no mmap (ENODEV, as the VFS says).
void* map_device(const OpenBus& open, void* addr, size_t len, int prot, int flags, int fd,
                 off_t off) {
  long r = -ENODEV;
  if (open.comedi) {
    try {
      r = open.comedi->mmap(addr, len, prot, flags, fd, off);
    } catch (...) {
      r = -EIO;
    }
  }
  if (r < 0 && r > -4096) {
    errno = static_cast<int>(-r);
    return MAP_FAILED;
  }
  user::forget(reinterpret_cast<void*>(r), len);
  return reinterpret_cast<void*>(r);
}
}  // namespace

HIL_EXPORT void* mmap(void* addr, size_t len, int prot, int flags, int fd, off_t off) {
  HIL_REAL(mmap);
  if (fd >= 0 && (flags & MAP_ANONYMOUS) == 0)
    if (const auto open = find(fd)) return map_device(*open, addr, len, prot, flags, fd, off);
  void* p = real_mmap(addr, len, prot, flags, fd, off);
  if (p != MAP_FAILED && (flags & MAP_FIXED) != 0) user::forget(p, len);
  return p;
}
HIL_EXPORT void* mmap64(void* addr, size_t len, int prot, int flags, int fd, off64_t off) {
  HIL_REAL(mmap64);
  if (fd >= 0 && (flags & MAP_ANONYMOUS) == 0)
    if (const auto open = find(fd))
      return map_device(*open, addr, len, prot, flags, fd, static_cast<off_t>(off));
  void* p = real_mmap64(addr, len, prot, flags, fd, off);
  if (p != MAP_FAILED && (flags & MAP_FIXED) != 0) user::forget(p, len);
  return p;
}

HIL_EXPORT int munmap(void* addr, size_t len) {
  HIL_REAL(munmap);
  user::forget(addr, len);
  const int r = real_munmap(addr, len);
  if (r == 0) comedi::unmapped(addr, len);
  return r;
}
HIL_EXPORT int mprotect(void* addr, size_t len, int prot) {
  HIL_REAL(mprotect);
  user::forget(addr, len);
  return real_mprotect(addr, len, prot);
}
HIL_EXPORT void* mremap(void* old, size_t old_len, size_t new_len, int flags, ...) {
  static const auto real = next_symbol<void* (*)(void*, size_t, size_t, int, ...)>("mremap");
  va_list ap;
  va_start(ap, flags);
  void* new_addr = (flags & MREMAP_FIXED) != 0 ? va_arg(ap, void*) : nullptr;
  va_end(ap);
  user::forget(old, old_len);
  if (new_addr != nullptr) user::forget(new_addr, new_len);
  void* p = real(old, old_len, new_len, flags, new_addr);
  if (p != MAP_FAILED && p != old) comedi::unmapped(old, old_len);  // (moved: no longer there)
  return p;
}
