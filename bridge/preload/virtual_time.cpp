// SPDX-License-Identifier: MIT
// The time interposers of libhil_preload.so (docs/virtual-time.md). In virtual-time mode
// (HIL_TIME=virtual with an engine) they serve the controller's clocks, sleeps, timeouts and
// timerfds from the run's virtual clock; otherwise, and for CPU-time clocks, they are libc's.
#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <sys/epoll.h>
#include <sys/select.h>
#include <sys/time.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include <sys/syscall.h>

#include <atomic>
#include <cstring>
#include <string>

#include "bridge/preload/preload_runtime.hpp"
#include "bridge/preload/user_memory.hpp"
#include "bridge/real_libc.hpp"

#define HIL_EXPORT extern "C" __attribute__((visibility("default")))

namespace hil::bridge {
namespace {

/// The runtime if this call is to be served virtually, else nullptr (then libc serves it).
PreloadRuntime* virtual_runtime() {
  if (t_in_runtime) return nullptr;
  PreloadRuntime& rt = PreloadRuntime::get();
  if (!rt.time_is_virtual()) return nullptr;
  if (!rt.activate() || !rt.time_is_virtual()) return nullptr;
  return &rt;
}

/// Says once per process that something breaks determinism (docs/virtual-time.md).
void warn_once(std::atomic<bool>& said, const char* what) {
  if (said.exchange(true)) return;
  PreloadRuntime::get().note(std::string("virtual time: ") + what);
}
std::atomic<bool> g_said_cpu_clock{false};

std::int64_t ms_to_ns(int timeout_ms) {
  return timeout_ms < 0 ? -1 : std::int64_t{timeout_ms} * 1'000'000;
}

/// Relative sleep with the nanosleep(2) contract: 0, or EINTR with the time left in `rem`.
int sleep_for(PreloadRuntime& rt, std::int64_t ns, timespec* rem, const char* what) {
  std::int64_t left = 0;
  const int rc = rt.sleep_for(ns, &left, what);
  if (rc == EINTR && rem != nullptr) *rem = to_timespec(left);
  return rc;
}

}  // namespace
}  // namespace hil::bridge

using namespace hil::bridge;

// --- clocks ------------------------------------------------------------------------------------

HIL_EXPORT int clock_gettime(clockid_t id, timespec* ts) {
  PreloadRuntime* rt = virtual_runtime();
  const ClockKind kind = classify(id);
  if (rt == nullptr) return real::clock_gettime(id, ts);
  if (kind == ClockKind::kReal) {
    warn_once(g_said_cpu_clock,
              "the program reads a CPU-time clock, which stays real: what it does with it depends "
              "on this host");
    return real::clock_gettime(id, ts);
  }
  *ts = to_timespec(rt->read_clock(kind));
  return 0;
}

HIL_EXPORT int clock_getres(clockid_t id, timespec* res) {
  static const auto real_fn = real::next<int (*)(clockid_t, timespec*)>("clock_getres");
  PreloadRuntime* rt = virtual_runtime();
  if (rt == nullptr || classify(id) == ClockKind::kReal) return real_fn(id, res);
  if (res != nullptr) *res = timespec{0, 1};  // virtual clocks count whole nanoseconds
  return 0;
}

HIL_EXPORT int gettimeofday(timeval* tv, void* tz) {
  static const auto real_fn = real::next<int (*)(timeval*, void*)>("gettimeofday");
  PreloadRuntime* rt = virtual_runtime();
  if (rt == nullptr) return real_fn(tv, tz);
  const std::int64_t ns = rt->read_clock(ClockKind::kRealtime);
  tv->tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  tv->tv_usec = static_cast<suseconds_t>((ns % 1'000'000'000) / 1000);
  if (tz != nullptr) std::memset(tz, 0, sizeof(struct timezone));  // UTC, no DST
  return 0;
}

HIL_EXPORT time_t time(time_t* out) {
  static const auto real_fn = real::next<time_t (*)(time_t*)>("time");
  PreloadRuntime* rt = virtual_runtime();
  if (rt == nullptr) return real_fn(out);
  const auto t = static_cast<time_t>(rt->read_clock(ClockKind::kRealtime) / 1'000'000'000);
  if (out != nullptr) *out = t;
  return t;
}

// --- sleeps ------------------------------------------------------------------------------------

HIL_EXPORT int clock_nanosleep(clockid_t id, int flags, const timespec* req, timespec* rem) {
  PreloadRuntime* rt = virtual_runtime();
  const ClockKind kind = classify(id);
  if (rt == nullptr || kind == ClockKind::kReal) {
    t_slept = true;
    return real::clock_nanosleep(id, flags, req, rem);
  }
  if (req == nullptr) return EFAULT;
  if (!valid_interval(*req)) return EINVAL;
  if ((flags & TIMER_ABSTIME) != 0) {
    // An absolute deadline: never a remaining time (POSIX), restarted by calling again.
    return rt->sleep_until(rt->engine_time(kind, to_ns(*req)), "clock_nanosleep");
  }
  return sleep_for(*rt, to_ns(*req), rem, "clock_nanosleep");
}

HIL_EXPORT int nanosleep(const timespec* req, timespec* rem) {
  static const auto real_fn = real::next<int (*)(const timespec*, timespec*)>("nanosleep");
  PreloadRuntime* rt = virtual_runtime();
  if (rt == nullptr) {
    t_slept = true;
    return real_fn(req, rem);
  }
  if (req == nullptr) {
    errno = EFAULT;
    return -1;
  }
  if (!valid_interval(*req)) {
    errno = EINVAL;
    return -1;
  }
  if (sleep_for(*rt, to_ns(*req), rem, "nanosleep") == EINTR) {
    errno = EINTR;
    return -1;
  }
  return 0;
}

HIL_EXPORT int usleep(useconds_t us) {
  static const auto real_fn = real::next<int (*)(useconds_t)>("usleep");
  PreloadRuntime* rt = virtual_runtime();
  if (rt == nullptr) {
    t_slept = true;
    return real_fn(us);
  }
  if (sleep_for(*rt, std::int64_t{us} * 1000, nullptr, "usleep") == EINTR) {
    errno = EINTR;
    return -1;
  }
  return 0;
}

HIL_EXPORT unsigned int sleep(unsigned int seconds) {
  static const auto real_fn = real::next<unsigned int (*)(unsigned int)>("sleep");
  PreloadRuntime* rt = virtual_runtime();
  if (rt == nullptr) {
    t_slept = true;
    return real_fn(seconds);
  }
  timespec rem{};
  if (sleep_for(*rt, std::int64_t{seconds} * 1'000'000'000, &rem, "sleep") == EINTR)
    return static_cast<unsigned int>(rem.tv_sec + (rem.tv_nsec > 0 ? 1 : 0));  // seconds not slept
  return 0;
}

// --- timers virtual time does not serve (docs/virtual-time.md "Not covered") ------------------
// They keep wall-clock time: their signal comes when the host says, not at the run's virtual
// time. Served as libc serves them; said once per process (the bridge report's notes).

namespace {
std::atomic<bool> g_said_wall_timer{false};
void warn_wall_timer(const char* what) {
  if (t_in_runtime || !PreloadRuntime::get().time_is_virtual() || g_said_wall_timer.exchange(true))
    return;
  PreloadRuntime::get().note(
      std::string("virtual time: the program arms ") + what +
      ", which keeps wall-clock time: its signal comes when this host says, not at the run's "
      "virtual time (use a timerfd or clock_nanosleep)");
}
}  // namespace

HIL_EXPORT unsigned int alarm(unsigned int seconds) {
  static const auto real_fn = real::next<unsigned int (*)(unsigned int)>("alarm");
  if (seconds != 0) warn_wall_timer("alarm()");
  return real_fn(seconds);
}

HIL_EXPORT int setitimer(int which, const struct itimerval* value, struct itimerval* old) {
  static const auto real_fn =
      real::next<int (*)(int, const struct itimerval*, struct itimerval*)>("setitimer");
  // (a bad pointer is the kernel's to answer: the value is only looked at when it is readable)
  struct itimerval v {};
  if (value != nullptr && user::read(&v, value, sizeof v) &&
      (v.it_value.tv_sec != 0 || v.it_value.tv_usec != 0))
    warn_wall_timer("setitimer()");
  return real_fn(which, value, old);
}

HIL_EXPORT int timer_create(clockid_t id, struct sigevent* event, timer_t* timer) {
  static const auto real_fn =
      real::next<int (*)(clockid_t, struct sigevent*, timer_t*)>("timer_create");
  warn_wall_timer("a POSIX timer (timer_create)");
  return real_fn(id, event, timer);
}

// --- waits with timeouts -----------------------------------------------------------------------

namespace {
const auto real_poll = real::next<int (*)(pollfd*, nfds_t, int)>("poll");
const auto real_ppoll =
    real::next<int (*)(pollfd*, nfds_t, const timespec*, const sigset_t*)>("ppoll");
const auto real_select = real::next<int (*)(int, fd_set*, fd_set*, fd_set*, timeval*)>("select");
const auto real_pselect =
    real::next<int (*)(int, fd_set*, fd_set*, fd_set*, const timespec*, const sigset_t*)>(
        "pselect");
const auto real_epoll_wait = real::next<int (*)(int, epoll_event*, int, int)>("epoll_wait");
const auto real_epoll_pwait =
    real::next<int (*)(int, epoll_event*, int, int, const sigset_t*)>("epoll_pwait");
const auto real_epoll_pwait2 =
    real::next<int (*)(int, epoll_event*, int, const timespec*, const sigset_t*)>("epoll_pwait2");

/// select/pselect: the sets are rewritten by each zero-timeout try, so every try starts from the
/// caller's originals.
struct FdSets {
  fd_set* sets[3];
  fd_set saved[3];
  FdSets(fd_set* r, fd_set* w, fd_set* e) : sets{r, w, e} {
    for (int i = 0; i < 3; ++i)
      if (sets[i] != nullptr) saved[i] = *sets[i];
  }
  void restore() {
    for (int i = 0; i < 3; ++i)
      if (sets[i] != nullptr) *sets[i] = saved[i];
  }
};
}  // namespace

HIL_EXPORT int poll(pollfd* fds, nfds_t n, int timeout_ms) {
  PreloadRuntime* rt = virtual_runtime();
  if (rt == nullptr) return real_poll(fds, n, timeout_ms);
  return rt->wait(
      ms_to_ns(timeout_ms), "poll", [&] { return real_poll(fds, n, 0); },
      [&] { return real_poll(fds, n, -1); });
}
HIL_EXPORT int __poll_chk(pollfd* fds, nfds_t n, int timeout_ms, size_t fdslen) {
  if (fdslen / sizeof(pollfd) < n) std::abort();
  return poll(fds, n, timeout_ms);
}

HIL_EXPORT int ppoll(pollfd* fds, nfds_t n, const timespec* timeout, const sigset_t* mask) {
  PreloadRuntime* rt = virtual_runtime();
  if (rt == nullptr) return real_ppoll(fds, n, timeout, mask);
  if (timeout != nullptr && !valid_interval(*timeout)) {
    errno = EINVAL;
    return -1;
  }
  const timespec zero{0, 0};
  return rt->wait(
      timeout != nullptr ? to_ns(*timeout) : -1, "ppoll",
      [&] { return real_ppoll(fds, n, &zero, mask); },
      [&] { return real_ppoll(fds, n, nullptr, mask); });
}
HIL_EXPORT int __ppoll_chk(pollfd* fds, nfds_t n, const timespec* timeout, const sigset_t* mask,
                           size_t fdslen) {
  if (fdslen / sizeof(pollfd) < n) std::abort();
  return ppoll(fds, n, timeout, mask);
}

HIL_EXPORT int select(int nfds, fd_set* r, fd_set* w, fd_set* e, timeval* timeout) {
  PreloadRuntime* rt = virtual_runtime();
  if (rt == nullptr) return real_select(nfds, r, w, e, timeout);
  if (timeout != nullptr &&
      (timeout->tv_sec < 0 || timeout->tv_usec < 0 || timeout->tv_usec >= 1'000'000)) {
    errno = EINVAL;
    return -1;
  }
  FdSets sets(r, w, e);
  std::int64_t left = -1;
  const std::int64_t t =
      timeout != nullptr ? std::int64_t{timeout->tv_sec} * 1'000'000'000 + timeout->tv_usec * 1000
                         : -1;
  const int rc = rt->wait(
      t, "select",
      [&] {
        sets.restore();
        timeval zero{0, 0};
        return real_select(nfds, r, w, e, &zero);
      },
      [&] {
        sets.restore();
        return real_select(nfds, r, w, e, nullptr);
      },
      &left);
  if (timeout != nullptr && left >= 0) {  // Linux select() reports the time not slept
    timeout->tv_sec = static_cast<time_t>(left / 1'000'000'000);
    timeout->tv_usec = static_cast<suseconds_t>((left % 1'000'000'000) / 1000);
  }
  return rc;
}

HIL_EXPORT int pselect(int nfds, fd_set* r, fd_set* w, fd_set* e, const timespec* timeout,
                       const sigset_t* mask) {
  PreloadRuntime* rt = virtual_runtime();
  if (rt == nullptr) return real_pselect(nfds, r, w, e, timeout, mask);
  if (timeout != nullptr && !valid_interval(*timeout)) {
    errno = EINVAL;
    return -1;
  }
  FdSets sets(r, w, e);
  const timespec zero{0, 0};
  return rt->wait(
      timeout != nullptr ? to_ns(*timeout) : -1, "pselect",
      [&] {
        sets.restore();
        return real_pselect(nfds, r, w, e, &zero, mask);
      },
      [&] {
        sets.restore();
        return real_pselect(nfds, r, w, e, nullptr, mask);
      });
}

HIL_EXPORT int epoll_wait(int epfd, epoll_event* events, int max, int timeout_ms) {
  PreloadRuntime* rt = virtual_runtime();
  if (rt == nullptr) return real_epoll_wait(epfd, events, max, timeout_ms);
  return rt->wait(
      ms_to_ns(timeout_ms), "epoll_wait", [&] { return real_epoll_wait(epfd, events, max, 0); },
      [&] { return real_epoll_wait(epfd, events, max, -1); });
}

HIL_EXPORT int epoll_pwait(int epfd, epoll_event* events, int max, int timeout_ms,
                           const sigset_t* mask) {
  PreloadRuntime* rt = virtual_runtime();
  if (rt == nullptr) return real_epoll_pwait(epfd, events, max, timeout_ms, mask);
  return rt->wait(
      ms_to_ns(timeout_ms), "epoll_pwait",
      [&] { return real_epoll_pwait(epfd, events, max, 0, mask); },
      [&] { return real_epoll_pwait(epfd, events, max, -1, mask); });
}

HIL_EXPORT int epoll_pwait2(int epfd, epoll_event* events, int max, const timespec* timeout,
                            const sigset_t* mask) {
  PreloadRuntime* rt = virtual_runtime();
  if (rt == nullptr) {
    if (real_epoll_pwait2 == nullptr) {
      errno = ENOSYS;
      return -1;
    }
    return real_epoll_pwait2(epfd, events, max, timeout, mask);
  }
  if (timeout != nullptr && !valid_interval(*timeout)) {
    errno = EINVAL;
    return -1;
  }
  return rt->wait(
      timeout != nullptr ? to_ns(*timeout) : -1, "epoll_pwait2",
      [&] { return real_epoll_pwait(epfd, events, max, 0, mask); },
      [&] { return real_epoll_pwait(epfd, events, max, -1, mask); });
}

// --- timerfd -------------------------------------------------------------------------------------

HIL_EXPORT int timerfd_create(int clockid, int flags) {
  static const auto real_fn = real::next<int (*)(int, int)>("timerfd_create");
  PreloadRuntime* rt = virtual_runtime();
  if (rt == nullptr) return real_fn(clockid, flags);
  return rt->timer_create(clockid, flags);
}

HIL_EXPORT int timerfd_settime(int fd, int flags, const itimerspec* value, itimerspec* old) {
  static const auto real_fn =
      real::next<int (*)(int, int, const itimerspec*, itimerspec*)>("timerfd_settime");
  PreloadRuntime& rt = PreloadRuntime::get();
  if (!rt.is_timer(fd)) return real_fn(fd, flags, value, old);
  const int rc = rt.timer_settime(fd, flags, value, old);
  rt.deliver_pending();
  return rc;
}

HIL_EXPORT int timerfd_gettime(int fd, itimerspec* value) {
  static const auto real_fn = real::next<int (*)(int, itimerspec*)>("timerfd_gettime");
  PreloadRuntime& rt = PreloadRuntime::get();
  if (!rt.is_timer(fd)) return real_fn(fd, value);
  const int rc = rt.timer_gettime(fd, value);
  rt.deliver_pending();
  return rc;
}
